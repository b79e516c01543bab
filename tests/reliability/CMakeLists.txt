# Reliability: what happens when rheovaned dies (kill -9) - the dead-man guard switches the rig
# off, and every point reported done survives in the recovered run (docs/SAFETY.md).
rheovane_add_test(reliability_journal_test SERIAL LABEL reliability TIMEOUT 120
  SOURCES journal_test.cpp DEPS rheovane::daemon)
rheovane_add_test(reliability_watchdog_test LABEL unit TIMEOUT 60
  SOURCES watchdog_test.cpp DEPS rheovane::daemon)

# The shipped systemd unit, checked by systemd-analyze against this build's binaries.
add_test(NAME reliability_systemd_unit
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/systemd_unit_test.sh ${PROJECT_SOURCE_DIR}/packaging/systemd/rheovaned.service
          $<TARGET_FILE:rheovaned> $<TARGET_FILE:rheovane-guard>)
set_tests_properties(reliability_systemd_unit PROPERTIES LABELS "reliability;unit" TIMEOUT 60)

find_program(RHEOVANE_SYSTEM_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT RHEOVANE_SYSTEM_PYTHON OR NOT TARGET rheovane-rig)
  message(WARNING "reliability tests need /usr/bin/python3 with python3-h5py and rheovane-rig")
  return()
endif()
set(RHEOVANE_RELIABILITY_ARGS --daemon $<TARGET_FILE:rheovaned> --cli $<TARGET_FILE:rheovane>
    --rig $<TARGET_FILE:rheovane-rig> --guard $<TARGET_FILE:rheovane-guard> --source-dir ${PROJECT_SOURCE_DIR})
add_test(NAME reliability_deadman
  COMMAND ${RHEOVANE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/deadman_test.py ${RHEOVANE_RELIABILITY_ARGS}
  WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
add_test(NAME reliability_kill_during_sweep
  COMMAND ${RHEOVANE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/kill_sweep_test.py ${RHEOVANE_RELIABILITY_ARGS}
  WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
# Real-time streams and a 2 s bound: alone on the cores.
set_tests_properties(reliability_deadman reliability_kill_during_sweep PROPERTIES
  LABELS reliability TIMEOUT 300 RUN_SERIAL TRUE)
# HDF5 write failures: the runs directory gone, and a file-size limit (RLIMIT_FSIZE) reached
# mid-run: a clear failed run naming the cause, the rig safe, the points written before kept in the
# .h5.part, the daemon serving and exiting 0 on SIGTERM.
set(RHEOVANE_STORAGE_ARGS --daemon $<TARGET_FILE:rheovaned> --source-dir ${PROJECT_SOURCE_DIR})
add_test(NAME reliability_storage_runs_dir_gone
  COMMAND ${RHEOVANE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/storage_failure_test.py ${RHEOVANE_STORAGE_ARGS} RunsDirGone)
add_test(NAME reliability_storage_file_size_limit
  COMMAND ${RHEOVANE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/storage_failure_test.py ${RHEOVANE_STORAGE_ARGS} FileSizeLimit)
set_tests_properties(reliability_storage_runs_dir_gone reliability_storage_file_size_limit PROPERTIES
  LABELS reliability TIMEOUT 120)
