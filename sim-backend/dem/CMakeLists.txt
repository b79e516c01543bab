# The embedded DEM engine (issue 4): the seed's spring-dashpot model, scenes, and the DEM-backed rig.
find_package(OpenMP REQUIRED COMPONENTS CXX)
file(GLOB RHEOVANE_DEM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
rheovane_add_layer(dem SOURCES ${RHEOVANE_DEM_SOURCES}
  DEPS rheovane::hal tomlplusplus::tomlplusplus OpenMP::OpenMP_CXX)
# Only the scene-key recorder uses the shared unread-key walk (keys/, header-only); giving the one
# file its include keeps the engine's kernels from being rebuilt for a change they never see.
set_property(SOURCE src/scene_values.cpp APPEND PROPERTY INCLUDE_DIRECTORIES ${PROJECT_SOURCE_DIR}/keys/include)
# sqrt without errno lets the compiler keep it inline and shared between uses in the force loop; the
# kernels never rely on errno or on floating-point traps.
target_compile_options(rheovane_dem PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-fno-math-errno -fno-trapping-math>)
