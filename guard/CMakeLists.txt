# The dead-man guard: switches the shaker and the motor supply off when rheovaned dies
# (docs/SAFETY.md, "The dead-man"). Drivers and hal only, never the daemon's internals, so that
# nothing the daemon got wrong can stop it; rheovaned links the library to switch the outputs
# off at its own start.
file(GLOB RHEOVANE_GUARD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(FILTER RHEOVANE_GUARD_SOURCES EXCLUDE REGEX ".*/guard_main\\.cpp$")
rheovane_add_layer(guard SOURCES ${RHEOVANE_GUARD_SOURCES}
  DEPS rheovane::hal rheovane::drivers tomlplusplus::tomlplusplus
  PRIVATE_DEPS spdlog::spdlog)

add_executable(rheovane-guard src/guard_main.cpp)
target_link_libraries(rheovane-guard PRIVATE rheovane::guard nlohmann_json::nlohmann_json spdlog::spdlog)
