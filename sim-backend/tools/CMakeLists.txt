# rheovane-sim: runs a DEM scene standalone (or, as `rheovane-sim campaign`, a grid of points over
# MPI ranks), writes observables to HDF5, prints its throughput.
add_executable(rheovane-sim rheovane_sim_main.cpp lammps_data.cpp campaign_command.cpp mpi_ranks.cpp)
target_link_libraries(rheovane-sim PRIVATE rheovane::settings rheovane::dem rheovane::campaign rheovane::hdf5 CLI11::CLI11
                      fmt::fmt)
# OpenMPI from Debian (libopenmpi-dev). Without it the campaign runs its points one by one and
# refuses, saying why, when mpirun starts it.
find_package(MPI COMPONENTS C)
if(MPI_C_FOUND)
  target_link_libraries(rheovane-sim PRIVATE MPI::MPI_C)
  # The C API only: mpi.h would otherwise pull in the removed C++ bindings (libmpi_cxx).
  target_compile_definitions(rheovane-sim PRIVATE RHEOVANE_HAVE_MPI=1 OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
  set(RHEOVANE_HAVE_MPI ON CACHE INTERNAL "rheovane-sim campaigns run under mpirun")
  get_filename_component(RHEOVANE_MPIEXEC "${MPIEXEC_EXECUTABLE}" ABSOLUTE CACHE)
else()
  message(STATUS "rheovane-sim: no MPI (libopenmpi-dev): campaigns run their points one by one")
  set(RHEOVANE_HAVE_MPI OFF CACHE INTERNAL "rheovane-sim campaigns run under mpirun")
endif()
