# Physics tests of the DEM engine (label physics; CI runs ctest -LE slow). Each file is one oracle.
rheovane_add_test(dem_contact_law_test LABEL physics SOURCES contact_law_test.cpp DEPS rheovane::dem)
rheovane_add_test(dem_collision_test LABEL physics SOURCES collision_test.cpp DEPS rheovane::dem)
rheovane_add_test(dem_energy_test LABEL physics SOURCES energy_test.cpp DEPS rheovane::dem)
rheovane_add_test(dem_incline_test LABEL physics SOURCES incline_test.cpp DEPS rheovane::dem)
rheovane_add_test(dem_vibrated_plate_test LABEL physics SOURCES vibrated_plate_test.cpp DEPS rheovane::dem)
rheovane_add_test(dem_hard_cases_test LABEL physics SOURCES hard_cases_test.cpp DEPS rheovane::dem)
rheovane_add_test(dem_reproducibility_test LABEL physics SOURCES reproducibility_test.cpp DEPS rheovane::dem)
rheovane_add_test(dem_wall_batch_test LABEL physics SOURCES wall_batch_test.cpp DEPS rheovane::dem)
rheovane_add_test(dem_rolling_test LABEL physics SOURCES rolling_test.cpp DEPS rheovane::dem)
rheovane_add_test(dem_long_row_test LABEL physics SOURCES long_row_test.cpp DEPS rheovane::dem)
rheovane_add_test(dem_rig_test LABEL physics SOURCES dem_rig_test.cpp DEPS rheovane::dem)
rheovane_add_test(dem_rig_materials_test LABEL physics SOURCES dem_rig_materials_test.cpp DEPS rheovane::dem)
rheovane_add_test(dem_neighbor_list_test LABEL unit SOURCES neighbor_list_test.cpp DEPS rheovane::dem)
rheovane_add_test(dem_atom_store_test LABEL unit SOURCES atom_store_test.cpp DEPS rheovane::dem)
rheovane_add_test(dem_kick_drift_test LABEL unit SOURCES kick_drift_test.cpp DEPS rheovane::dem)
# The standalone tool end to end, on the seed box: NAME, RC (its exit code), EXPECT (a regex its
# output must match), optional H5 (a file it writes, opened and checked), ARGS. run_expect.py checks
# all of them: ctest's PASS_REGULAR_EXPRESSION alone would ignore the exit code.
find_program(RHEOVANE_SYSTEM_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
function(rheovane_sim_test name)
  cmake_parse_arguments(T "" "RC;EXPECT;H5" "ARGS" ${ARGN})
  set(h5)
  if(T_H5)
    set(h5 --h5 ${T_H5})
  endif()
  add_test(NAME ${name}
    COMMAND ${RHEOVANE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/run_expect.py --rc ${T_RC} --expect "${T_EXPECT}" ${h5}
            -- $<TARGET_FILE:rheovane-sim> ${PROJECT_SOURCE_DIR}/scenes/dem-seed-box.toml ${T_ARGS})
  set_tests_properties(${name} PROPERTIES LABELS physics TIMEOUT 120)
endfunction()
if(TARGET rheovane-sim AND RHEOVANE_SYSTEM_PYTHON)
  # A small box runs, writes HDF5 (opened: finite samples against increasing time) and ends with
  # its throughput line.
  rheovane_sim_test(dem_rheovane_sim_runs_a_scene RC 0
    ARGS --steps 400 --no-settle --quiet --set box.grains=100 --set contact.e_g=0.8
         --out ${CMAKE_CURRENT_BINARY_DIR}/dem_tool_test.h5
    H5 ${CMAKE_CURRENT_BINARY_DIR}/dem_tool_test.h5
    EXPECT "wrote .*dem_tool_test.h5.*\nthroughput: [0-9.e+]+ atom-steps/s")
  rheovane_sim_test(dem_rheovane_sim_refuses_a_stiff_contact RC 3
    ARGS --steps 10 --set contact.e_g=0.99
    EXPECT "refused: timestep dt = 0.0005 refused: grain-grain contact")
  # --threads overrides the scene's [dem] threads (which is still checked, not reported unread).
  rheovane_sim_test(dem_rheovane_sim_threads_flag_overrides_the_scene RC 0
    ARGS --steps 50 --no-settle --quiet --set box.grains=100 --threads 2
    EXPECT "throughput: [0-9.e+]+ atom-steps/s .*, 2 threads\\)")
  # A misspelt key (here in the wrong table) is refused, with the right one suggested, not ignored.
  rheovane_sim_test(dem_rheovane_sim_refuses_an_unknown_key RC 2
    ARGS --steps 10 --set dem.e_g=0.9
    EXPECT "'dem.e_g' \\(did you mean 'contact.e_g'\\?\\) not used by this scene")
endif()
# The file rheovane-sim --out writes, opened and checked as NeXus (not only its log line).
if(TARGET rheovane-sim AND RHEOVANE_SYSTEM_PYTHON)
  add_test(NAME dem_rheovane_sim_writes_nexus
    COMMAND ${RHEOVANE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/sim_output_nexus_test.py $<TARGET_FILE:rheovane-sim>
            ${PROJECT_SOURCE_DIR}/scenes/dem-seed-box.toml $<TARGET_FILE:rheovane>)
  set_tests_properties(dem_rheovane_sim_writes_nexus PROPERTIES LABELS physics TIMEOUT 120)
endif()
# The LAMMPS values typed into collision_test.cpp equal the committed logs (to 1e-12); with `lmp`
# installed, LAMMPS is run again on the decks and must reproduce the logs (12 runs of lmp, ~40 s
# on a loaded machine: label slow, run by hand).
if(RHEOVANE_SYSTEM_PYTHON)
  add_test(NAME dem_lammps_reference_values
    COMMAND ${RHEOVANE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/lammps/regenerate.py --check-typed)
  set_tests_properties(dem_lammps_reference_values PROPERTIES LABELS physics TIMEOUT 60)
  find_program(RHEOVANE_LMP NAMES lmp)
  if(RHEOVANE_LMP)
    add_test(NAME dem_lammps_logs_reproduce
      COMMAND ${RHEOVANE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/lammps/regenerate.py --rerun)
    set_tests_properties(dem_lammps_logs_reproduce PROPERTIES LABELS "physics;slow" TIMEOUT 300)
  endif()
endif()
# The rig's fluidization frequency against the seed's f1 = sqrt(g/A)/2pi, through the campaign
# command (4 points of the 2600-grain rig, ~5 min on this machine: label slow, run by hand).
if(TARGET rheovane-sim AND RHEOVANE_SYSTEM_PYTHON)
  add_test(NAME dem_rig_f1_within_10_percent
    COMMAND ${RHEOVANE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/rig_f1_test.py --sim $<TARGET_FILE:rheovane-sim>
            --source-dir ${PROJECT_SOURCE_DIR})
  set_tests_properties(dem_rig_f1_within_10_percent PROPERTIES LABELS "physics;slow" TIMEOUT 1800)
endif()
