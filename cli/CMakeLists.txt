# rheovane: the technician's client. Talks JSON-RPC to rheovaned; `analyze` runs locally.
file(GLOB RHEOVANE_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(FILTER RHEOVANE_CLI_SOURCES EXCLUDE REGEX ".*/main\\.cpp$")
rheovane_add_layer(cli SOURCES ${RHEOVANE_CLI_SOURCES}
  DEPS rheovane::protocols rheovane::analysis Boost::system CLI11::CLI11 rheovane::hdf5 PkgConfig::PLPLOT OpenSSL::SSL)
target_include_directories(rheovane_cli PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/src>)
add_executable(rheovane src/main.cpp)
target_link_libraries(rheovane PRIVATE rheovane::cli)
