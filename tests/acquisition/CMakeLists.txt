# The acquisition loop: ring buffer, settling test, live == batch, soak with bursts, stalled
# subscriber, throttled storage (unit: each runs an emulated sweep in well under a minute).
rheovane_add_test(acquisition_test LABEL unit TIMEOUT 240
  SOURCES ring_test.cpp settle_test.cpp loop_test.cpp live_hub_test.cpp
  DEPS rheovane::daemon)
