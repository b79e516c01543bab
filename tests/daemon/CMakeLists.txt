rheovane_add_test(daemon_test LABEL unit
  SOURCES limits_test.cpp storage_test.cpp sweep_engine_test.cpp api_test.cpp config_test.cpp rig_state_test.cpp
          run_point_sink_test.cpp
  DEPS rheovane::daemon)
# The supervisor on the surrogate rig with injected faults: real threads, a paced scene; alone.
rheovane_add_test(supervisor_test LABEL reliability SERIAL
  SOURCES supervisor_test.cpp
  DEPS rheovane::daemon)
# A driver's failure detail through the sweep engine to the run file (real drivers on the wire rig).
rheovane_add_test(daemon_driver_detail_test SERIAL LABEL e2e TIMEOUT 120 SOURCES driver_detail_test.cpp
  DEPS rheovane::daemon)
rheovane_add_test(daemon_hostile_input_test LABEL security
  SOURCES hostile_input_test.cpp
  DEPS rheovane::daemon)
# The plan queue's core without threads or sockets: order, edits, its file, the plan checks, the fits.
rheovane_add_test(queue_core_test LABEL unit
  SOURCES queue_core_test.cpp
  DEPS rheovane::daemon)
# The adaptive sweep on the surrogate rig through the sweep engine (pace 0, no sockets).
rheovane_add_test(adaptive_sweep_test LABEL physics TIMEOUT 120
  SOURCES adaptive_sweep_test.cpp
  DEPS rheovane::daemon)
# Statistical: 40 surrogate sweeps (pace 0), each its own seed and grid offset; f1 +- err against
# the true f1.
rheovane_add_test(daemon_f1_coverage_test LABEL physics TIMEOUT 300 SOURCES f1_coverage_test.cpp DEPS rheovane::daemon)
