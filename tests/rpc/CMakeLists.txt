# RPC tests link rheovane_rpc_transport (cmake/RheovaneRpcTransport.cmake): the transport and the
# CLI's clients without the sim, driver, storage and analysis layers.

rheovane_add_test(rpc_http_routes_test LABEL unit SOURCES http_routes_test.cpp rpc_test_dispatcher.cpp DEPS rheovane_rpc_transport)
rheovane_add_test(rpc_server_test LABEL unit TIMEOUT 120
  SOURCES rpc_test_support.cpp rpc_test_dispatcher.cpp rpc_http_test.cpp rpc_websocket_test.cpp rpc_lifecycle_test.cpp rpc_client_test.cpp
  DEPS rheovane_rpc_transport)
rheovane_add_test(rpc_hostile_input_test LABEL security TIMEOUT 60
  SOURCES rpc_test_support.cpp rpc_test_dispatcher.cpp rpc_hostile_input_test.cpp
  DEPS rheovane_rpc_transport)
