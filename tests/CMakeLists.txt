# One folder per area; each adds its own tests with a label: unit, e2e, physics, slow.
include(GoogleTest)
function(rheovane_add_test name)
  # SERIAL: the tests stream in real time (ptys, loopback sockets) and must not share the cores.
  # LABEL takes one or more labels (unit security).
  cmake_parse_arguments(ARG "SERIAL" "TIMEOUT" "LABEL;SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE rheovane::settings GTest::gtest_main GTest::gmock ${ARG_DEPS})
  target_compile_definitions(${name} PRIVATE
    RHEOVANE_SOURCE_DIR="${PROJECT_SOURCE_DIR}" RHEOVANE_BINARY_DIR="${PROJECT_BINARY_DIR}")
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  set(serial FALSE)
  if(ARG_SERIAL)
    set(serial TRUE)
  endif()
  gtest_discover_tests(${name} PROPERTIES TIMEOUT ${ARG_TIMEOUT} RUN_SERIAL ${serial}
                       DISCOVERY_TIMEOUT 60)
  # The labels go in a file of our own, included after the discovered tests: passed in PROPERTIES,
  # a list of two labels ("security;unit") was flattened into the property list, so the second
  # label became a property name and TIMEOUT and RUN_SERIAL were lost for those tests.
  set(labels_file ${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake)
  file(WRITE ${labels_file}
       "if(DEFINED ${name}_TESTS)\n  set_tests_properties(\${${name}_TESTS} PROPERTIES LABELS \"${ARG_LABEL}\")\nendif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${labels_file})
endfunction()

file(GLOB RHEOVANE_TEST_AREAS LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(area ${RHEOVANE_TEST_AREAS})
  if(IS_DIRECTORY ${area} AND EXISTS ${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
