# Pure codecs, no I/O: JSON-RPC 2.0 messages, and (drivers issue) SCPI, USBTMC, optoNCDT, CANopen.
file(GLOB RHEOVANE_PROTOCOLS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
rheovane_add_layer(protocols SOURCES ${RHEOVANE_PROTOCOLS_SOURCES} DEPS nlohmann_json::nlohmann_json rheovane::keys)
