cmake_minimum_required(VERSION 3.25)
project(rheovane VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Experiment control and data acquisition for a vibrated-granular vane rheometer")

include(cmake/RheovaneOptions.cmake)
include(cmake/RheovaneDependencies.cmake)

enable_testing()

# Layers, lowest first; each folder is one library target and may only use those above it.
add_subdirectory(hal)
add_subdirectory(keys)
add_subdirectory(protocols)
add_subdirectory(analysis)
add_subdirectory(drivers)
add_subdirectory(guard)
add_subdirectory(sim-backend)
add_subdirectory(daemon)
add_subdirectory(cli)
add_subdirectory(web)

if(RHEOVANE_BUILD_TESTS OR RHEOVANE_BUILD_BENCH)
  include(cmake/RheovaneRpcTransport.cmake)
endif()
if(RHEOVANE_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(RHEOVANE_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# cmake --install build/release [--prefix /usr/local]: the programs, the scenes, the config, the
# systemd unit, the Python client, bash completion and man pages (docs/SAFETY.md says how to enable the unit).
include(GNUInstallDirs)
install(TARGETS rheovaned rheovane rheovane-guard rheovane-sim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
if(TARGET rheovane-rig)
  install(TARGETS rheovane-rig RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
install(DIRECTORY scenes/ DESTINATION ${CMAKE_INSTALL_DATADIR}/rheovane/scenes FILES_MATCHING PATTERN "*.toml")
install(FILES config/rheovaned.toml DESTINATION ${CMAKE_INSTALL_DATADIR}/rheovane/config)
install(FILES packaging/systemd/rheovaned.service DESTINATION ${CMAKE_INSTALL_DATADIR}/rheovane/systemd)
install(FILES clients/python/rheovane_client.py clients/python/example_sweep_plot.py
        DESTINATION ${CMAKE_INSTALL_DATADIR}/rheovane/python)
install(FILES packaging/bash-completion/rheovane DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions)
install(FILES docs/SAFETY.md docs/SECURITY.md docs/DRIVERS.md docs/DASHBOARD.md README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
foreach(program rheovane rheovane-sim rheovane-guard)
  target_compile_definitions(${program} PRIVATE RHEOVANE_VERSION="${PROJECT_VERSION}")
endforeach()
include(cmake/ManPages.cmake)
