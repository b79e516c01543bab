# rpc_load: a bounded JSON-RPC load generator over kept-alive HTTP (see docs/performance/rpc.md).
# It links the transport sources directly (as tests/rpc does), not rheovane::daemon/rheovane::cli,
# which would pull in the sim, driver, storage and analysis layers for nothing.
if(NOT TARGET rheovane_rpc_transport)
  add_library(rheovane_rpc_transport STATIC
    ${PROJECT_SOURCE_DIR}/daemon/src/rpc_server.cpp
    ${PROJECT_SOURCE_DIR}/daemon/src/http_routes.cpp
    ${PROJECT_SOURCE_DIR}/cli/src/rpc_client.cpp
    ${PROJECT_SOURCE_DIR}/cli/src/ws_client.cpp)
  target_include_directories(rheovane_rpc_transport PUBLIC
    ${PROJECT_SOURCE_DIR}/daemon/include ${PROJECT_SOURCE_DIR}/daemon/src ${PROJECT_SOURCE_DIR}/cli/src)
  target_link_libraries(rheovane_rpc_transport PUBLIC
    rheovane::settings rheovane::protocols Boost::system spdlog::spdlog Threads::Threads)
endif()

add_executable(rpc_load rpc_load.cpp)
target_link_libraries(rpc_load PRIVATE rheovane_rpc_transport CLI11::CLI11)

add_executable(rheovane_bench_jsonrpc dispatcher_bench.cpp)
target_link_libraries(rheovane_bench_jsonrpc PRIVATE rheovane::protocols benchmark::benchmark)

add_executable(rpc_broadcast rpc_broadcast.cpp)
target_link_libraries(rpc_broadcast PRIVATE rheovane_rpc_transport CLI11::CLI11)
