# acq_bench: the acquisition loop's throughput (synthetic sources at rising rates until drops)
# and its sample-to-storage / sample-to-subscriber latency, alone and under RPC load from
# another process (rpc_load). Figures: docs/performance/acquisition.md.
add_executable(acq_bench acq_bench.cpp)
target_link_libraries(acq_bench PRIVATE rheovane::daemon rheovane::cli CLI11::CLI11)

add_executable(settle_table settle_table.cpp)
target_link_libraries(settle_table PRIVATE rheovane::daemon CLI11::CLI11)

# acq_cost_bench: CPU while idle and during a surrogate sweep, abort latency under CPU load.
add_executable(acq_cost_bench acq_cost_bench.cpp)
target_link_libraries(acq_cost_bench PRIVATE rheovane::daemon CLI11::CLI11)
