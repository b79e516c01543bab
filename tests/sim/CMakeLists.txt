rheovane_add_test(sim_surrogate_test LABEL unit
  SOURCES surrogate_model_test.cpp surrogate_rig_test.cpp scene_test.cpp
  DEPS rheovane::sim rheovane::analysis)
