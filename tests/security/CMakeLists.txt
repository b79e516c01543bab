# Access control: tokens, roles, Origins, limits, the audit trail (label security).
rheovane_add_test(security_unit_test LABEL "security;unit" SOURCES auth_unit_test.cpp DEPS rheovane::daemon)
target_include_directories(security_unit_test PRIVATE ${PROJECT_SOURCE_DIR}/daemon/src)  # http_routes.hpp
find_program(RHEOVANE_OPENSSL NAMES openssl)
if(RHEOVANE_OPENSSL)  # the tests make their self-signed certificates with it
  rheovane_add_test(security_tls_unit_test LABEL "security;unit" SOURCES tls_unit_test.cpp DEPS rheovane::daemon)
  target_include_directories(security_tls_unit_test PRIVATE ${PROJECT_SOURCE_DIR}/daemon/src)  # tls_context.hpp
endif()

find_program(RHEOVANE_SECURITY_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(RHEOVANE_SECURITY_PYTHON)
  # The real daemon on the emulated rig: the method x caller matrix, the hostile inputs, the
  # audit trail and the priority path under batches. Loopback only, bounded (about a minute).
  add_test(NAME security_access_e2e
    COMMAND ${RHEOVANE_SECURITY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/access_test.py
            --daemon $<TARGET_FILE:rheovaned> --cli $<TARGET_FILE:rheovane> --source-dir ${PROJECT_SOURCE_DIR}
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  # Timing assertions (priority path, slowloris): run alone.
  set_tests_properties(security_access_e2e PROPERTIES LABELS "security;e2e" TIMEOUT 300 RUN_SERIAL TRUE)
  # [server] tls_cert / tls_key with a self-signed certificate made by the test (openssl req -x509):
  # https and wss with a token, plain http refused, the CLI's --cafile, the config errors.
  if(RHEOVANE_OPENSSL)
    add_test(NAME security_tls_e2e
      COMMAND ${RHEOVANE_SECURITY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/tls_test.py
              --daemon $<TARGET_FILE:rheovaned> --cli $<TARGET_FILE:rheovane> --source-dir ${PROJECT_SOURCE_DIR}
      WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
    set_tests_properties(security_tls_e2e PROPERTIES LABELS "security;e2e" TIMEOUT 120)
  endif()
endif()
