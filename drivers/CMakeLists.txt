# Transports (TCP, serial, SocketCAN, USBTMC over libusb) and one class per instrument.
file(GLOB RHEOVANE_DRIVERS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
rheovane_add_layer(drivers SOURCES ${RHEOVANE_DRIVERS_SOURCES}
  DEPS rheovane::hal rheovane::protocols tomlplusplus::tomlplusplus
  PRIVATE_DEPS Boost::system PkgConfig::LIBUSB spdlog::spdlog)
