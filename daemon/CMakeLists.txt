# rheovaned: sweep engine, interlocks, storage, JSON-RPC server, config.
file(GLOB RHEOVANE_DAEMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(FILTER RHEOVANE_DAEMON_SOURCES EXCLUDE REGEX ".*/main\\.cpp$")
rheovane_add_layer(daemon SOURCES ${RHEOVANE_DAEMON_SOURCES}
  DEPS rheovane::hal rheovane::protocols rheovane::analysis rheovane::sim rheovane::drivers rheovane::guard
       Boost::system spdlog::spdlog tomlplusplus::tomlplusplus rheovane::hdf5 rheovane::keys OpenSSL::SSL OpenSSL::Crypto)
target_compile_definitions(rheovane_daemon PUBLIC RHEOVANE_VERSION="${PROJECT_VERSION}")
if(TARGET rheovane_virtual_instruments AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/wire_rig.cpp)
  target_link_libraries(rheovane_daemon PUBLIC rheovane::virtual_instruments)
  target_compile_definitions(rheovane_daemon PUBLIC RHEOVANE_HAVE_WIRE_EMULATION=1)
endif()

# systemd's notify and watchdog protocol (daemon/src/watchdog.cpp); without it the daemon runs,
# and says in its log that it cannot be watched.
pkg_check_modules(LIBSYSTEMD IMPORTED_TARGET libsystemd)
if(LIBSYSTEMD_FOUND)
  target_link_libraries(rheovane_daemon PRIVATE PkgConfig::LIBSYSTEMD)
  target_compile_definitions(rheovane_daemon PRIVATE RHEOVANE_HAVE_SYSTEMD=1)
else()
  message(WARNING "libsystemd not found (scripts/install-deps.sh): rheovaned will not talk to systemd's watchdog")
endif()

add_executable(rheovaned src/main.cpp)
target_link_libraries(rheovaned PRIVATE rheovane::daemon CLI11::CLI11)
add_dependencies(rheovaned rheovane-guard)  # rheovaned starts the guard on a hardware rig
