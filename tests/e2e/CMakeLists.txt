# End-to-end: the real daemon on the emulated rig, driven by the real CLI and by raw HTTP.
find_program(RHEOVANE_SYSTEM_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT RHEOVANE_SYSTEM_PYTHON)
  message(WARNING "e2e tests need /usr/bin/python3 with python3-h5py (scripts/install-deps.sh)")
  return()
endif()
add_test(NAME e2e_emulated_sweep
  COMMAND ${RHEOVANE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/emulated_sweep_test.py
          --daemon $<TARGET_FILE:rheovaned> --cli $<TARGET_FILE:rheovane> --source-dir ${PROJECT_SOURCE_DIR}
  WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
# Real-time wire emulation inside: run alone, so parallel tests do not starve its streams.
set_tests_properties(e2e_emulated_sweep PROPERTIES LABELS e2e TIMEOUT 600 RUN_SERIAL TRUE)
# The supervisor through the daemon: an interlock trip from an injected fault, the latched fault
# and rig.reset, pause --now / resume. Paced scenes (real time): alone.
add_test(NAME e2e_supervision
  COMMAND ${RHEOVANE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/supervision_test.py
          --daemon $<TARGET_FILE:rheovaned> --cli $<TARGET_FILE:rheovane> --source-dir ${PROJECT_SOURCE_DIR}
  WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(e2e_supervision PROPERTIES LABELS "reliability;e2e" TIMEOUT 300 RUN_SERIAL TRUE)
# The CLI as a new user meets it: material, ranges, stalled points, JSON errors, unknown
# commands, a server that is not rheovaned, watch with no sweep (pace = 0 scene: not serial).
add_test(NAME e2e_cli_user
  COMMAND ${RHEOVANE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/cli_user_test.py
          --daemon $<TARGET_FILE:rheovaned> --cli $<TARGET_FILE:rheovane> --source-dir ${PROJECT_SOURCE_DIR}
  WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(e2e_cli_user PROPERTIES LABELS e2e TIMEOUT 300)
# The plan queue: order and edits while it runs, validation at add, an operator step, restart and
# kill -9, the amplitude series' fits (a scene paced to real time where a plan must be caught
# running; waits on the daemon's state with deadlines, so it stands parallel load).
add_test(NAME e2e_queue
  COMMAND ${RHEOVANE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/queue_test.py
          --daemon $<TARGET_FILE:rheovaned> --cli $<TARGET_FILE:rheovane> --source-dir ${PROJECT_SOURCE_DIR}
  WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(e2e_queue PROPERTIES LABELS "e2e;reliability" TIMEOUT 300)
# An adaptive sweep through the daemon and the CLI, the run file read back (pace = 0: not serial).
add_test(NAME e2e_adaptive_sweep
  COMMAND ${RHEOVANE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/adaptive_sweep_test.py
          --daemon $<TARGET_FILE:rheovaned> --cli $<TARGET_FILE:rheovane> --source-dir ${PROJECT_SOURCE_DIR}
  WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(e2e_adaptive_sweep PROPERTIES LABELS e2e TIMEOUT 120)
# The shaker's calibration round trip on the wire scene: real drivers in real time, alone.
add_test(NAME e2e_calibration_roundtrip
  COMMAND ${RHEOVANE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/calibration_roundtrip_test.py
          --daemon $<TARGET_FILE:rheovaned> --cli $<TARGET_FILE:rheovane> --source-dir ${PROJECT_SOURCE_DIR}
          $<$<TARGET_EXISTS:rheovane-rig>:--rig> $<$<TARGET_EXISTS:rheovane-rig>:$<TARGET_FILE:rheovane-rig>>
  WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(e2e_calibration_roundtrip PROPERTIES LABELS e2e TIMEOUT 300 RUN_SERIAL TRUE)
# Signals to the daemon and the CLI during a sweep, `rheovane abort`, exit code 5, concurrent
# clients: a real-time (pace 1) scene, so alone.
add_test(NAME e2e_cli_signals
  COMMAND ${RHEOVANE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/signals_test.py
          --daemon $<TARGET_FILE:rheovaned> --cli $<TARGET_FILE:rheovane> --source-dir ${PROJECT_SOURCE_DIR}
  WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(e2e_cli_signals PROPERTIES LABELS "e2e;reliability" TIMEOUT 300 RUN_SERIAL TRUE)
