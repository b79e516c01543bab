# Analysis layer: omega, Welch (against scipy golden files), peaks, transitions, streaming.
rheovane_add_test(rheovane_analysis_tests LABEL unit
  SOURCES test_omega.cpp test_welch.cpp test_peaks.cpp test_transitions.cpp test_fits.cpp
          test_streaming.cpp test_omega_velocity_noise.cpp
  DEPS rheovane::analysis nlohmann_json::nlohmann_json)
# 1e8 samples streamed (a few seconds optimised; slow under the sanitizers).
rheovane_add_test(rheovane_analysis_huge_tests LABEL slow TIMEOUT 900
  SOURCES test_streaming_huge.cpp
  DEPS rheovane::analysis)
# `rheovane analyze` on CSV and HDF5 files (needs the cli library, which holds the command).
if(TARGET rheovane_cli)
  rheovane_add_test(rheovane_analyze_cli_tests LABEL unit
    SOURCES test_analyze_cli.cpp
    DEPS rheovane::cli rheovane::analysis rheovane::hdf5)
endif()
