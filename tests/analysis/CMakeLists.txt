# Analysis layer: omega, Welch (against scipy golden files), peaks, transitions, streaming.
rheovane_add_test(rheovane_analysis_tests LABEL unit
  SOURCES test_omega.cpp test_welch.cpp test_peaks.cpp test_transitions.cpp test_fits.cpp
  DEPS rheovane::analysis nlohmann_json::nlohmann_json)
