# Fuzzing of every decoder. Always: fuzz_replay_test runs each body over its seed corpus and
# seeded mutations (g++ or clang, part of the unit label). Opt-in: -DRHEOVANE_FUZZ=ON with
# clang++ builds one libFuzzer executable per body (fuzz_scpi, fuzz_optoncdt, fuzz_canopen,
# fuzz_usbtmc) with ASan+UBSan; see docs/DRIVERS.md for the short CI run and the long run.
set(RHEOVANE_FUZZ_BODIES scpi optoncdt canopen usbtmc)
set(RHEOVANE_FUZZ_BODY_SOURCES)
foreach(b ${RHEOVANE_FUZZ_BODIES})
  list(APPEND RHEOVANE_FUZZ_BODY_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${b}.cpp)
endforeach()

rheovane_add_test(fuzz_replay_test LABEL unit TIMEOUT 120
  SOURCES replay_test.cpp ${RHEOVANE_FUZZ_BODY_SOURCES}
  DEPS rheovane::protocols rheovane::virtual_instruments)

# The whole way in (HTTP bytes -> router -> dispatcher -> the daemon's handlers on the surrogate
# rig), replayed over its corpus under g++. build_rpc_entry_fuzzer.sh builds its libFuzzer
# executable with clang++ against a g++ build's libraries (docs/SECURITY.md has the long run).
rheovane_add_test(fuzz_rpc_entry_replay_test LABEL security TIMEOUT 300
  SOURCES rpc_entry_replay_test.cpp fuzz_rpc_entry.cpp
  DEPS rheovane::daemon)
target_include_directories(fuzz_rpc_entry_replay_test PRIVATE ${PROJECT_SOURCE_DIR}/daemon/src)

option(RHEOVANE_FUZZ "Build libFuzzer targets (needs clang++ and libclang-rt-14-dev)" OFF)
if(RHEOVANE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "RHEOVANE_FUZZ needs clang++: configure with -DCMAKE_CXX_COMPILER=clang++")
  endif()
  # The decoders are compiled into each fuzzer so libFuzzer's coverage reaches them.
  get_filename_component(RHEOVANE_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)
  set(RHEOVANE_FUZZ_CODEC_SOURCES
    ${RHEOVANE_ROOT}/protocols/src/scpi.cpp ${RHEOVANE_ROOT}/protocols/src/optoncdt.cpp
    ${RHEOVANE_ROOT}/protocols/src/canopen.cpp ${RHEOVANE_ROOT}/protocols/src/usbtmc.cpp
    ${RHEOVANE_ROOT}/sim-backend/instruments/src/scpi_device.cpp
    ${RHEOVANE_ROOT}/sim-backend/instruments/src/virtual_function_generator.cpp
    ${RHEOVANE_ROOT}/sim-backend/instruments/src/virtual_dc_supply.cpp
    ${RHEOVANE_ROOT}/sim-backend/instruments/src/virtual_usbtmc.cpp
    ${RHEOVANE_ROOT}/sim-backend/instruments/src/rig_host.cpp)
  foreach(b ${RHEOVANE_FUZZ_BODIES})
    add_executable(fuzz_${b} libfuzzer_entry.cpp fuzz_${b}.cpp ${RHEOVANE_FUZZ_CODEC_SOURCES})
    target_include_directories(fuzz_${b} PRIVATE ${RHEOVANE_ROOT}/protocols/include
                               ${RHEOVANE_ROOT}/sim-backend/instruments/include
                               ${RHEOVANE_ROOT}/sim-backend/include)
    target_link_libraries(fuzz_${b} PRIVATE rheovane::settings rheovane::hal tomlplusplus::tomlplusplus)
    target_compile_definitions(fuzz_${b} PRIVATE RHEOVANE_FUZZ_BODY=rheovane::fuzz::${b})
    target_compile_options(fuzz_${b} PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
    target_link_options(fuzz_${b} PRIVATE -fsanitize=fuzzer,address,undefined)
  endforeach()
  # In an all-clang build the whole entry links the daemon like any other target.
  add_executable(fuzz_rpc_entry libfuzzer_entry.cpp fuzz_rpc_entry.cpp)
  target_include_directories(fuzz_rpc_entry PRIVATE ${RHEOVANE_ROOT}/daemon/src)
  target_link_libraries(fuzz_rpc_entry PRIVATE rheovane::daemon)
  target_compile_definitions(fuzz_rpc_entry PRIVATE RHEOVANE_FUZZ_BODY=rheovane::fuzz::rpc_entry
                             RHEOVANE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_compile_options(fuzz_rpc_entry PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  target_link_options(fuzz_rpc_entry PRIVATE -fsanitize=fuzzer,address,undefined)
endif()
