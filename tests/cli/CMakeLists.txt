rheovane_add_test(cli_test LABEL unit SOURCES cli_test.cpp DEPS rheovane::cli)
