rheovane_add_test(protocols_jsonrpc_test LABEL unit
  SOURCES jsonrpc_dispatcher_test.cpp jsonrpc_batch_test.cpp jsonrpc_discover_test.cpp jsonrpc_params_test.cpp
          jsonrpc_robustness_test.cpp
  DEPS rheovane::protocols)
rheovane_add_test(protocols_jsonrpc_limits_test LABEL security
  SOURCES jsonrpc_limits_test.cpp
  DEPS rheovane::protocols)
