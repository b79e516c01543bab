# Physics tests of the DEM engine (label physics; CI runs ctest -LE slow). Each file is one oracle.
rheovane_add_test(dem_contact_law_test LABEL physics SOURCES contact_law_test.cpp DEPS rheovane::dem)
rheovane_add_test(dem_collision_test LABEL physics SOURCES collision_test.cpp DEPS rheovane::dem)
rheovane_add_test(dem_energy_test LABEL physics SOURCES energy_test.cpp DEPS rheovane::dem)
rheovane_add_test(dem_incline_test LABEL physics SOURCES incline_test.cpp DEPS rheovane::dem)
rheovane_add_test(dem_vibrated_plate_test LABEL physics SOURCES vibrated_plate_test.cpp DEPS rheovane::dem)
rheovane_add_test(dem_hard_cases_test LABEL physics SOURCES hard_cases_test.cpp DEPS rheovane::dem)
rheovane_add_test(dem_reproducibility_test LABEL physics SOURCES reproducibility_test.cpp DEPS rheovane::dem)
rheovane_add_test(dem_rig_test LABEL physics SOURCES dem_rig_test.cpp DEPS rheovane::dem)
