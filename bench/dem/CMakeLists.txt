# DEM benchmarks: accuracy-vs-time tables, cost of effects, rig cost against grain count, memory.
# The LAMMPS comparison is compare_lammps.sh (it needs the lmp binary). Figures: docs/performance/dem.md.
add_executable(dem_tradeoffs_bench tradeoffs_bench.cpp)
target_link_libraries(dem_tradeoffs_bench PRIVATE rheovane::settings rheovane::dem)
target_compile_definitions(dem_tradeoffs_bench PRIVATE RHEOVANE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(dem_sync_latency sync_latency.cpp)
target_link_libraries(dem_sync_latency PRIVATE rheovane::settings rheovane::dem)
