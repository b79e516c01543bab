# Drivers, codecs, transports and virtual instruments. Conformance suites run against the
# virtual instruments, or against real ones when RHEOVANE_*_ADDRESS is set (docs/DRIVERS.md).
set(RHEOVANE_DRIVER_TEST_DEPS rheovane::drivers rheovane::virtual_instruments rheovane::protocols)

rheovane_add_test(protocols_scpi_test LABEL unit TIMEOUT 30 SOURCES scpi_codec_test.cpp DEPS rheovane::protocols)
rheovane_add_test(drivers_scpi_conformance_test LABEL unit TIMEOUT 60
  SOURCES scpi_conformance_test.cpp DEPS ${RHEOVANE_DRIVER_TEST_DEPS})
rheovane_add_test(drivers_generator_load_test LABEL unit TIMEOUT 60
  SOURCES generator_load_test.cpp DEPS ${RHEOVANE_DRIVER_TEST_DEPS})
rheovane_add_test(drivers_supply_protection_test LABEL unit TIMEOUT 60
  SOURCES supply_protection_test.cpp DEPS ${RHEOVANE_DRIVER_TEST_DEPS})
# Timing assertions (a 300 ms reply timeout answered within 0.8 s, back-off within 2-3 s): alone.
rheovane_add_test(drivers_scpi_fault_test LABEL unit TIMEOUT 60 SERIAL
  SOURCES scpi_fault_test.cpp DEPS ${RHEOVANE_DRIVER_TEST_DEPS})
rheovane_add_test(drivers_outcome_detail_test LABEL unit TIMEOUT 60
  SOURCES outcome_detail_test.cpp DEPS ${RHEOVANE_DRIVER_TEST_DEPS})
rheovane_add_test(protocols_optoncdt_test LABEL unit TIMEOUT 30 SOURCES optoncdt_codec_test.cpp DEPS rheovane::protocols)
rheovane_add_test(drivers_laser_test SERIAL LABEL unit TIMEOUT 60 SOURCES laser_test.cpp DEPS ${RHEOVANE_DRIVER_TEST_DEPS})
rheovane_add_test(protocols_canopen_test LABEL unit TIMEOUT 30 SOURCES canopen_codec_test.cpp DEPS rheovane::protocols)
# SDO answered before its 100 ms timeout (asserted < 90 ms): alone.
rheovane_add_test(drivers_encoder_test LABEL unit TIMEOUT 60 SERIAL SOURCES encoder_test.cpp DEPS ${RHEOVANE_DRIVER_TEST_DEPS})
# The daemon's wire emulation (needs the daemon library, absent in partial builds).
if(TARGET rheovane_daemon AND EXISTS ${PROJECT_SOURCE_DIR}/daemon/src/wire_rig.cpp)
  rheovane_add_test(drivers_wire_rig_test SERIAL LABEL e2e TIMEOUT 60 SOURCES wire_rig_test.cpp DEPS rheovane::daemon)
endif()
rheovane_add_test(drivers_usbtmc_test LABEL unit TIMEOUT 60 SOURCES usbtmc_test.cpp DEPS ${RHEOVANE_DRIVER_TEST_DEPS})
rheovane_add_test(drivers_pyvisa_test LABEL unit TIMEOUT 60 SOURCES pyvisa_test.cpp DEPS ${RHEOVANE_DRIVER_TEST_DEPS})
rheovane_add_test(drivers_hardware_rig_test LABEL unit TIMEOUT 60 SOURCES hardware_rig_test.cpp DEPS ${RHEOVANE_DRIVER_TEST_DEPS})
if(TARGET rheovane-rig)
  rheovane_add_test(drivers_rheovane_rig_tool_test LABEL e2e TIMEOUT 60 SOURCES rheovane_rig_tool_test.cpp
    DEPS rheovane::drivers nlohmann_json::nlohmann_json)
  target_compile_definitions(drivers_rheovane_rig_tool_test PRIVATE RHEOVANE_RIG_EXE="$<TARGET_FILE:rheovane-rig>")
  add_dependencies(drivers_rheovane_rig_tool_test rheovane-rig)
endif()
rheovane_add_test(drivers_can_timestamp_test LABEL unit TIMEOUT 30 SOURCES can_timestamp_test.cpp DEPS ${RHEOVANE_DRIVER_TEST_DEPS})
# `rheovaned check` against rheovane-rig in its own process (the hardware path); real-time
# streams measured for a second each: alone on the cores.
find_program(RHEOVANE_CHECK_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(RHEOVANE_CHECK_PYTHON AND TARGET rheovane-rig AND TARGET rheovaned)
  add_test(NAME drivers_check_command_test
    COMMAND ${RHEOVANE_CHECK_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_command_test.py --daemon $<TARGET_FILE:rheovaned>
            --rig $<TARGET_FILE:rheovane-rig> --source-dir ${PROJECT_SOURCE_DIR}
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(drivers_check_command_test PROPERTIES LABELS e2e TIMEOUT 180 RUN_SERIAL TRUE)
endif()
# The shaker calibration file: round trip, atomic replace, refusals naming file and row.
rheovane_add_test(drivers_calibration_file_test LABEL unit TIMEOUT 30 SOURCES calibration_file_test.cpp DEPS rheovane::drivers)
