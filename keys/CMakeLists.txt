# Names a user types (JSON-RPC parameters, config and scene keys): the did-you-mean match (std
# only) and the registry/recorder of known TOML keys (toml++). Header-only, so protocols, the
# sim-backend and the daemon share one mechanism without a link-order dependency between them.
add_library(rheovane_keys INTERFACE)
add_library(rheovane::keys ALIAS rheovane_keys)
target_include_directories(rheovane_keys INTERFACE $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(rheovane_keys INTERFACE rheovane::settings)
