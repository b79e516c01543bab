# Virtual instruments: each serves its real wire protocol over a real OS transport (loopback
# TCP for SCPI, a pseudo-terminal for the laser, a datagram CAN stand-in for the encoder, the
# USBTMC bulk seam), driven by an in-process virtual rig. Never depends on rheovane::drivers.
file(GLOB RHEOVANE_VI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(rheovane_virtual_instruments ${RHEOVANE_VI_SOURCES})
add_library(rheovane::virtual_instruments ALIAS rheovane_virtual_instruments)
target_include_directories(rheovane_virtual_instruments PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(rheovane_virtual_instruments
  PUBLIC rheovane::settings rheovane::hal rheovane::protocols rheovane::sim Threads::Threads
  PRIVATE Boost::system nlohmann_json::nlohmann_json)

# rheovane-rig SCENE: the virtual rig alone; prints its endpoints as one JSON line.
if(NOT RHEOVANE_SCRATCH AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/tools/rheovane_rig_main.cpp)
  add_executable(rheovane-rig tools/rheovane_rig_main.cpp)
  target_link_libraries(rheovane-rig PRIVATE rheovane::virtual_instruments)
endif()
