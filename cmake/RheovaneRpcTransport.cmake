# The RPC transport (daemon/src/rpc_server.cpp, http_routes.cpp) and the CLI's clients
# (cli/src/rpc_client.cpp, ws_client.cpp) built on their own, for the RPC tests and load generators:
# rheovane::daemon and rheovane::cli also pull in the sim, driver, storage and analysis layers,
# which those do not need.
add_library(rheovane_rpc_transport STATIC
  ${PROJECT_SOURCE_DIR}/daemon/src/rpc_server.cpp
  ${PROJECT_SOURCE_DIR}/daemon/src/http_routes.cpp
  ${PROJECT_SOURCE_DIR}/daemon/src/static_files.cpp
  ${PROJECT_SOURCE_DIR}/daemon/src/rpc_workers.cpp
  ${PROJECT_SOURCE_DIR}/daemon/src/tls_context.cpp
  ${PROJECT_SOURCE_DIR}/cli/src/rpc_client.cpp
  ${PROJECT_SOURCE_DIR}/cli/src/tls_client.cpp
  ${PROJECT_SOURCE_DIR}/cli/src/ws_client.cpp)
target_include_directories(rheovane_rpc_transport PUBLIC
  ${PROJECT_SOURCE_DIR}/daemon/include ${PROJECT_SOURCE_DIR}/daemon/src ${PROJECT_SOURCE_DIR}/cli/src)
target_link_libraries(rheovane_rpc_transport PUBLIC
  rheovane::settings rheovane::protocols Boost::system spdlog::spdlog Threads::Threads OpenSSL::SSL)
