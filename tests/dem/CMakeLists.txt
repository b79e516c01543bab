# Physics tests of the DEM engine (label physics; CI runs ctest -LE slow). Each file is one oracle.
rheovane_add_test(dem_contact_law_test LABEL physics SOURCES contact_law_test.cpp DEPS rheovane::dem)
rheovane_add_test(dem_collision_test LABEL physics SOURCES collision_test.cpp DEPS rheovane::dem)
rheovane_add_test(dem_energy_test LABEL physics SOURCES energy_test.cpp DEPS rheovane::dem)
rheovane_add_test(dem_incline_test LABEL physics SOURCES incline_test.cpp DEPS rheovane::dem)
rheovane_add_test(dem_vibrated_plate_test LABEL physics SOURCES vibrated_plate_test.cpp DEPS rheovane::dem)
rheovane_add_test(dem_hard_cases_test LABEL physics SOURCES hard_cases_test.cpp DEPS rheovane::dem)
rheovane_add_test(dem_reproducibility_test LABEL physics SOURCES reproducibility_test.cpp DEPS rheovane::dem)
rheovane_add_test(dem_rig_test LABEL physics SOURCES dem_rig_test.cpp DEPS rheovane::dem)
# The standalone tool end to end: a small box runs, writes HDF5 and ends with its throughput line.
if(TARGET rheovane-sim)
  add_test(NAME dem_rheovane_sim_runs_a_scene
           COMMAND rheovane-sim ${PROJECT_SOURCE_DIR}/scenes/dem-seed-box.toml --steps 400 --no-settle --quiet
                   --set box.grains=100 --set contact.e_g=0.8 --out ${CMAKE_CURRENT_BINARY_DIR}/dem_tool_test.h5)
  set_tests_properties(dem_rheovane_sim_runs_a_scene PROPERTIES LABELS physics TIMEOUT 120
                       PASS_REGULAR_EXPRESSION "wrote .*dem_tool_test.h5.*\nthroughput: [0-9.e+]+ atom-steps/s")
  add_test(NAME dem_rheovane_sim_refuses_a_stiff_contact
           COMMAND rheovane-sim ${PROJECT_SOURCE_DIR}/scenes/dem-seed-box.toml --steps 10 --set contact.e_g=0.99)
  set_tests_properties(dem_rheovane_sim_refuses_a_stiff_contact PROPERTIES LABELS physics TIMEOUT 60
                       PASS_REGULAR_EXPRESSION "refused: timestep dt = 0.0005 refused: grain-grain contact")
  # --threads overrides the scene's [dem] threads (which is still checked, not reported unread).
  add_test(NAME dem_rheovane_sim_threads_flag_overrides_the_scene
           COMMAND rheovane-sim ${PROJECT_SOURCE_DIR}/scenes/dem-seed-box.toml --steps 50 --no-settle --quiet
                   --set box.grains=100 --threads 2)
  set_tests_properties(dem_rheovane_sim_threads_flag_overrides_the_scene PROPERTIES LABELS physics TIMEOUT 60
                       PASS_REGULAR_EXPRESSION "throughput: [0-9.e+]+ atom-steps/s .*, 2 threads\\)")
  # A misspelt key (here in the wrong table) is refused, with the right one suggested, not ignored.
  add_test(NAME dem_rheovane_sim_refuses_an_unknown_key
           COMMAND rheovane-sim ${PROJECT_SOURCE_DIR}/scenes/dem-seed-box.toml --steps 10 --set dem.e_g=0.9)
  set_tests_properties(dem_rheovane_sim_refuses_an_unknown_key PROPERTIES LABELS physics TIMEOUT 60
                       PASS_REGULAR_EXPRESSION "'dem.e_g' \\(did you mean 'contact.e_g'\\?\\) not used by this scene")
endif()
