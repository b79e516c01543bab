# The acquisition loop: ring buffer, settling test, live == batch, soak with bursts, stalled
# subscriber, throttled storage (unit: each runs an emulated sweep in well under a minute).
rheovane_add_test(acquisition_test LABEL unit TIMEOUT 240
  SOURCES ring_test.cpp settle_test.cpp loop_test.cpp live_hub_test.cpp config_test.cpp dwell_test.cpp
          monitor_test.cpp lost_and_pace_test.cpp
  DEPS rheovane::daemon)

# live.signals: theta and Delta Z binned for the dashboard (unit, milliseconds).
rheovane_add_test(live_signals_test LABEL unit SOURCES live_signals_test.cpp DEPS rheovane::daemon)

# Abort at 100 moments of a paced sweep under a CPU load the test makes (reliability, ~1.5 min;
# serial: it measures wall-clock latency and loads the cores itself).
rheovane_add_test(acquisition_reliability_test LABEL reliability TIMEOUT 400 SERIAL
  SOURCES abort_test.cpp
  DEPS rheovane::daemon)

# rheovane watch against the real daemon (e2e): live notifications, sequence numbers, stored omega.
find_program(RHEOVANE_ACQ_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(RHEOVANE_ACQ_PYTHON)
  add_test(NAME e2e_acquisition_watch
    COMMAND ${RHEOVANE_ACQ_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/watch_e2e_test.py
            --daemon $<TARGET_FILE:rheovaned> --cli $<TARGET_FILE:rheovane> --source-dir ${PROJECT_SOURCE_DIR})
  set_tests_properties(e2e_acquisition_watch PROPERTIES LABELS e2e TIMEOUT 180)
endif()
