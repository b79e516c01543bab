rheovane_add_test(daemon_test LABEL unit
  SOURCES limits_test.cpp storage_test.cpp sweep_engine_test.cpp api_test.cpp config_test.cpp
  DEPS rheovane::daemon)
# A driver's failure detail through the sweep engine to the run file (real drivers on the wire rig).
rheovane_add_test(daemon_driver_detail_test SERIAL LABEL e2e TIMEOUT 120 SOURCES driver_detail_test.cpp
  DEPS rheovane::daemon)
