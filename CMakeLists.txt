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

if(RHEOVANE_BUILD_TESTS OR RHEOVANE_BUILD_BENCH)
  include(cmake/RheovaneRpcTransport.cmake)
endif()
if(RHEOVANE_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(RHEOVANE_BUILD_BENCH)
  add_subdirectory(bench)
endif()
