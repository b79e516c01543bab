# The embedded DEM engine (issue 4): the seed's spring-dashpot model, scenes, and the DEM-backed rig.
find_package(OpenMP REQUIRED COMPONENTS CXX)
file(GLOB RHEOVANE_DEM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
rheovane_add_layer(dem SOURCES ${RHEOVANE_DEM_SOURCES}
  DEPS rheovane::hal tomlplusplus::tomlplusplus OpenMP::OpenMP_CXX)
# sqrt without errno lets the compiler keep it inline and shared between uses in the force loop; the
# kernels never rely on errno or on floating-point traps.
target_compile_options(rheovane_dem PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-fno-math-errno -fno-trapping-math>)
