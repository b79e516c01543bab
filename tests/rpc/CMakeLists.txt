# The RPC transport (daemon/src/rpc_server.cpp, http_routes.cpp) and the CLI's clients
# (cli/src/rpc_client.cpp, ws_client.cpp) built on their own: rheovane::daemon and rheovane::cli
# also pull in the sim, driver, storage and analysis layers, which these tests do not need.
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

rheovane_add_test(rpc_http_routes_test LABEL unit SOURCES http_routes_test.cpp rpc_test_dispatcher.cpp DEPS rheovane_rpc_transport)
rheovane_add_test(rpc_server_test LABEL unit TIMEOUT 120
  SOURCES rpc_test_support.cpp rpc_test_dispatcher.cpp rpc_http_test.cpp rpc_websocket_test.cpp rpc_lifecycle_test.cpp rpc_client_test.cpp
  DEPS rheovane_rpc_transport)
