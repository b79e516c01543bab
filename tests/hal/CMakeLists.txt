# The hal's result type: what callers rely on (cheap success, the message kept, comparisons).
rheovane_add_test(hal_outcome_test LABEL unit TIMEOUT 30 SOURCES outcome_test.cpp DEPS rheovane::hal rheovane::sim)
