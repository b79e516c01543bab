# The dashboard: its HTTP routes without a server (unit), and the page in headless Chromium
# against the real daemon on an emulated rig (browser; Debian's chromium, chromium-driver and
# python3-selenium, from scripts/install-deps.sh). The route test has one label: rheovane_add_test
# hands a second one to gtest_discover_tests as a property name (CMake 3.25), dropping it.
rheovane_add_test(dashboard_routes_test LABEL unit SOURCES static_files_test.cpp DEPS rheovane_rpc_transport)

find_program(RHEOVANE_SYSTEM_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT RHEOVANE_SYSTEM_PYTHON)
  message(WARNING "the browser test needs /usr/bin/python3 with python3-selenium (scripts/install-deps.sh)")
  return()
endif()
# Screenshots go to the build tree (artifacts); bench/web and DASHBOARD.md say how to refresh docs/images.
add_test(NAME browser_dashboard
  COMMAND ${RHEOVANE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/dashboard_test.py
          --daemon $<TARGET_FILE:rheovaned> --source-dir ${PROJECT_SOURCE_DIR}
          --artifacts ${CMAKE_CURRENT_BINARY_DIR}/artifacts
  WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
# A paced (real-time) scene and a browser: alone, so the live frames are not starved.
set_tests_properties(browser_dashboard PROPERTIES LABELS "browser;e2e" TIMEOUT 240 RUN_SERIAL TRUE)
