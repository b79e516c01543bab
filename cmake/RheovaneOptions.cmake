option(RHEOVANE_BUILD_TESTS "Build the test suite" ON)
option(RHEOVANE_BUILD_BENCH "Build the benchmarks" ON)
option(RHEOVANE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# One interface target carries the project's compile settings; nothing global is edited.
add_library(rheovane_settings INTERFACE)
add_library(rheovane::settings ALIAS rheovane_settings)
target_compile_features(rheovane_settings INTERFACE cxx_std_20)
target_compile_options(rheovane_settings INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion>)
if(RHEOVANE_SANITIZE)
  target_compile_options(rheovane_settings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(rheovane_settings INTERFACE -fsanitize=address,undefined)
endif()

# Helper: declare a layer library with public headers under include/.
function(rheovane_add_layer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  if(NOT ARG_SOURCES)
    # A layer whose sources are still to come keeps the build configurable.
    set(ARG_SOURCES ${CMAKE_CURRENT_BINARY_DIR}/rheovane_${name}_empty.cpp)
    file(WRITE ${ARG_SOURCES} "// layer ${name} has no sources yet\n")
  endif()
  add_library(rheovane_${name} ${ARG_SOURCES})
  add_library(rheovane::${name} ALIAS rheovane_${name})
  target_include_directories(rheovane_${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:include>)
  target_link_libraries(rheovane_${name} PUBLIC rheovane::settings ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
endfunction()
