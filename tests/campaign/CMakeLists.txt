# Campaigns of DEM points (issue 13): the spec, the transient test, and the tool end to end
# (resume after a kill, the same bits on one rank or two, a tiny campaign under mpirun -np 2).
rheovane_add_test(campaign_spec_test LABEL unit SOURCES spec_test.cpp DEPS rheovane::campaign)
rheovane_add_test(campaign_transient_test LABEL unit SOURCES transient_test.cpp DEPS rheovane::campaign)
find_program(RHEOVANE_SYSTEM_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(TARGET rheovane-sim AND RHEOVANE_SYSTEM_PYTHON)
  set(mpi_args)
  if(RHEOVANE_HAVE_MPI AND RHEOVANE_MPIEXEC)
    set(mpi_args --mpirun ${RHEOVANE_MPIEXEC})
  endif()
  add_test(NAME campaign_e2e
    COMMAND ${RHEOVANE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/campaign_e2e_test.py --sim $<TARGET_FILE:rheovane-sim>
            --source-dir ${PROJECT_SOURCE_DIR} ${mpi_args})
  # Runs two ranks: it must not share the two cores with other tests.
  set_tests_properties(campaign_e2e PROPERTIES LABELS e2e TIMEOUT 240 RUN_SERIAL TRUE)
endif()
