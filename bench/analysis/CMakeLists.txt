# Analysis benchmarks: speed (Google Benchmark), accuracy tables, and PSD time next to scipy.
add_executable(rheovane_bench_analysis bench_analysis.cpp)
target_link_libraries(rheovane_bench_analysis PRIVATE rheovane::settings rheovane::analysis benchmark::benchmark)

add_executable(rheovane_analysis_accuracy accuracy.cpp)
target_link_libraries(rheovane_analysis_accuracy PRIVATE rheovane::settings rheovane::analysis)

add_executable(rheovane_psd_timing psd_timing.cpp)
target_link_libraries(rheovane_psd_timing PRIVATE rheovane::settings rheovane::analysis)
