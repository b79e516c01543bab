# Accuracy of f1 and f2 against rig time: uniform grids and adaptive plans (docs/performance/plans.md).
add_executable(rheovane_plans_accuracy plans_accuracy.cpp)
target_link_libraries(rheovane_plans_accuracy PRIVATE rheovane::daemon rheovane::sim)
