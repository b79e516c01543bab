# The Python client against the emulated daemon (python3-websocket and python3-matplotlib from
# scripts/install-deps.sh, for subscribe() and the worked example).
find_program(RHEOVANE_SYSTEM_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT RHEOVANE_SYSTEM_PYTHON)
  message(WARNING "client tests need /usr/bin/python3 (scripts/install-deps.sh)")
  return()
endif()
add_test(NAME e2e_python_client
  COMMAND ${RHEOVANE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/python_client_test.py
          --daemon $<TARGET_FILE:rheovaned> --source-dir ${PROJECT_SOURCE_DIR}
  WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(e2e_python_client PROPERTIES LABELS e2e TIMEOUT 300)

# silx (python3-silx) opens a run file and draws omega(f) with its error bars by default.
add_test(NAME e2e_silx_opens_run_file
  COMMAND ${RHEOVANE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/silx_view_test.py
          --daemon $<TARGET_FILE:rheovaned> --source-dir ${PROJECT_SOURCE_DIR}
  WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(e2e_silx_opens_run_file PROPERTIES LABELS e2e TIMEOUT 300 ENVIRONMENT QT_QPA_PLATFORM=offscreen)
