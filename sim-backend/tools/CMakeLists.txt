# rheovane-sim: runs a DEM scene standalone, writes its observables to HDF5, prints its throughput.
add_executable(rheovane-sim rheovane_sim_main.cpp h5_series.cpp lammps_data.cpp)
target_link_libraries(rheovane-sim PRIVATE rheovane::settings rheovane::dem rheovane::hdf5 CLI11::CLI11)
