# The install rules (cmake --install into a temporary prefix).
add_test(NAME install_puts_everything_in_place
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${PROJECT_BINARY_DIR})
set_tests_properties(install_puts_everything_in_place PROPERTIES LABELS unit TIMEOUT 120)
