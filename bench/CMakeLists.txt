# Benchmarks (not tests): each area adds its own; figures go to docs/PERFORMANCE.md.
file(GLOB RHEOVANE_BENCH_AREAS LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(area ${RHEOVANE_BENCH_AREAS})
  if(IS_DIRECTORY ${area} AND EXISTS ${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
