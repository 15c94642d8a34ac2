# tests/hal: CANopen codecs, the pure CiA 402 master against a fake bus, the
# HAL backend over an in-process port, and the DBC against a candump log.
wmr_add_gtest(test_canopen_codec SOURCES test_canopen_codec.cpp LIBS wmr_cia402 LABELS hal)
wmr_add_gtest(test_cia402_master SOURCES test_cia402_master.cpp LIBS wmr_cia402 wmr_io LABELS hal)
wmr_add_gtest(test_cia402_hal SOURCES test_cia402_hal.cpp LIBS wmr_cia402 wmr_io LABELS hal)
set_tests_properties(test_cia402_master PROPERTIES
  ENVIRONMENT "WMR_CANDUMP_LOG=${CMAKE_CURRENT_BINARY_DIR}/fake_bus_candump.log;WMR_CANDUMP_LOG_FIXED_EXTRA=${CMAKE_CURRENT_BINARY_DIR}/fake_bus_fixed_extra.log")

# The candump log written by test_cia402_master decodes with tools/wmr.dbc
# (cantools from the project's .venv, tools/bootstrap).
set_tests_properties(test_cia402_master PROPERTIES FIXTURES_SETUP wmr_fake_bus_log)
add_test(NAME hal_dbc_decodes_fake_bus_log
  COMMAND ${PROJECT_SOURCE_DIR}/.venv/bin/python ${CMAKE_CURRENT_SOURCE_DIR}/decode_candump_log.py
          ${PROJECT_SOURCE_DIR}/tools/wmr.dbc ${CMAKE_CURRENT_BINARY_DIR}/fake_bus_candump.log --require-all)
set_tests_properties(hal_dbc_decodes_fake_bus_log PROPERTIES LABELS "unit;hal" FIXTURES_REQUIRED wmr_fake_bus_log)
# docs/can.md's boot table (frame column) is what the master sends, byte for
# byte: the default boot, and a fixed mapping with the doc's example extra writes
# (tests/vcan/cases/216_can_boot_table.sh checks the same on vcan)
add_test(NAME hal_boot_table_matches_fake_bus_log
  COMMAND ${PROJECT_SOURCE_DIR}/.venv/bin/python ${CMAKE_CURRENT_SOURCE_DIR}/check_boot_table.py
          ${PROJECT_SOURCE_DIR}/tools/wmr.dbc ${PROJECT_SOURCE_DIR}/docs/can.md ${CMAKE_CURRENT_BINARY_DIR}/fake_bus_candump.log)
add_test(NAME hal_boot_table_fixed_extra_matches_fake_bus_log
  COMMAND ${PROJECT_SOURCE_DIR}/.venv/bin/python ${CMAKE_CURRENT_SOURCE_DIR}/check_boot_table.py
          ${PROJECT_SOURCE_DIR}/tools/wmr.dbc ${PROJECT_SOURCE_DIR}/docs/can.md
          ${CMAKE_CURRENT_BINARY_DIR}/fake_bus_fixed_extra.log --fixed --extra)
# ... and a log that differs from the table is caught: the fixed-mapping log is not the default table
add_test(NAME hal_boot_table_rejects_other_log
  COMMAND ${PROJECT_SOURCE_DIR}/.venv/bin/python ${CMAKE_CURRENT_SOURCE_DIR}/check_boot_table.py
          ${PROJECT_SOURCE_DIR}/tools/wmr.dbc ${PROJECT_SOURCE_DIR}/docs/can.md ${CMAKE_CURRENT_BINARY_DIR}/fake_bus_fixed_extra.log)
set_tests_properties(hal_boot_table_matches_fake_bus_log hal_boot_table_fixed_extra_matches_fake_bus_log
  PROPERTIES LABELS "unit;hal" FIXTURES_REQUIRED wmr_fake_bus_log)
set_tests_properties(hal_boot_table_rejects_other_log PROPERTIES LABELS "unit;hal" FIXTURES_REQUIRED wmr_fake_bus_log
  WILL_FAIL TRUE)
# ... and the decoder does reject what the DBC does not know (exit status 1)
foreach(bad unknown_id wrong_length)
  add_test(NAME hal_dbc_rejects_${bad}
    COMMAND ${PROJECT_SOURCE_DIR}/.venv/bin/python ${CMAKE_CURRENT_SOURCE_DIR}/decode_candump_log.py
            ${PROJECT_SOURCE_DIR}/tools/wmr.dbc ${CMAKE_CURRENT_SOURCE_DIR}/data/${bad}.log)
  set_tests_properties(hal_dbc_rejects_${bad} PROPERTIES LABELS "unit;hal" WILL_FAIL TRUE)
endforeach()

# The simulated drive of sim/cia402 on its own and against the master, with the plant.
if(TARGET wmr_sim_cia402 AND TARGET wmr_plant)
  wmr_add_gtest(test_sim_drive SOURCES test_sim_drive.cpp LIBS wmr_sim_cia402 wmr_plant wmr_cia402 wmr_io LABELS hal)
endif()

# Benchmark (a built executable, not a CTest test: it needs vcan and prints
# timings). Run: tools/vcan-vm -- <build>/tests/hal/bench_can_roundtrip
if(TARGET wmr_hal_socketcan AND TARGET wmr-sim-drives)
  add_executable(bench_can_roundtrip bench_can_roundtrip.cpp)
  target_link_libraries(bench_can_roundtrip PRIVATE wmr_hal_socketcan wmr_io)
  target_compile_definitions(bench_can_roundtrip PRIVATE WMR_CONFIG_DIR="${WMR_CONFIG_DIR}"
                             WMR_SIM_DRIVES="$<TARGET_FILE:wmr-sim-drives>")
  add_dependencies(bench_can_roundtrip wmr-sim-drives)
  wmr_warnings(bench_can_roundtrip)
endif()

# The command lines of the two drive tools (no SocketCAN needed: arguments are
# checked before a socket is opened).
if(TARGET wmr-sim-drives AND TARGET wmr-can-master)
  wmr_add_gtest(test_drive_tools_cli SOURCES test_drive_tools_cli.cpp LABELS hal)
  target_compile_definitions(test_drive_tools_cli PRIVATE WMR_SIM_DRIVES_EXE="$<TARGET_FILE:wmr-sim-drives>"
                             WMR_CAN_MASTER_EXE="$<TARGET_FILE:wmr-can-master>")
  add_dependencies(test_drive_tools_cli wmr-sim-drives wmr-can-master)
endif()
