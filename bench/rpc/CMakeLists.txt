# rpc_load: a bounded JSON-RPC load generator over kept-alive HTTP (see docs/performance/rpc.md).
# It links rheovane_rpc_transport (cmake/RheovaneRpcTransport.cmake), not rheovane::daemon/rheovane::cli,
# which would pull in the sim, driver, storage and analysis layers for nothing.

add_executable(rpc_load rpc_load.cpp)
target_link_libraries(rpc_load PRIVATE rheovane_rpc_transport CLI11::CLI11)

add_executable(rheovane_bench_jsonrpc dispatcher_bench.cpp)
target_link_libraries(rheovane_bench_jsonrpc PRIVATE rheovane::protocols benchmark::benchmark)

add_executable(rpc_broadcast rpc_broadcast.cpp)
target_link_libraries(rpc_broadcast PRIVATE rheovane_rpc_transport CLI11::CLI11)
