# tests/hal: CANopen codecs, the pure CiA 402 master against a fake bus, the
# HAL backend over an in-process port, and the DBC against a candump log.
wmr_add_gtest(test_canopen_codec SOURCES test_canopen_codec.cpp LIBS wmr_cia402 LABELS hal)
wmr_add_gtest(test_cia402_master SOURCES test_cia402_master.cpp LIBS wmr_cia402 wmr_io LABELS hal)
wmr_add_gtest(test_cia402_hal SOURCES test_cia402_hal.cpp LIBS wmr_cia402 wmr_io LABELS hal)
set_tests_properties(test_cia402_master PROPERTIES
  ENVIRONMENT "WMR_CANDUMP_LOG=${CMAKE_CURRENT_BINARY_DIR}/fake_bus_candump.log;WMR_CANDUMP_LOG_FIXED_EXTRA=${CMAKE_CURRENT_BINARY_DIR}/fake_bus_fixed_extra.log")

# The candump log written by test_cia402_master decodes with tools/wmr.dbc
# (test_candump_dbc.py under pytest, cantools from the project's .venv, tools/bootstrap).
set_tests_properties(test_cia402_master PROPERTIES FIXTURES_SETUP wmr_fake_bus_log)
set(_wmr_venv_py ${PROJECT_SOURCE_DIR}/.venv/bin/python)
set(_wmr_fake_log ${CMAKE_CURRENT_BINARY_DIR}/fake_bus_candump.log)
set(_wmr_fixed_log ${CMAKE_CURRENT_BINARY_DIR}/fake_bus_fixed_extra.log)
wmr_add_pytest(hal_dbc_decodes_fake_bus_log FILE ${CMAKE_CURRENT_SOURCE_DIR}/test_candump_dbc.py
  PYTHON ${_wmr_venv_py} LABELS unit hal ARGS -k "not test_decoder_rejects" --candump-log ${_wmr_fake_log} --require-all)
# docs/can.md's boot table (frame column) is what the master sends, byte for
# byte: the default boot, and a fixed mapping with the doc's example extra writes
# (tests/vcan/cases/216_can_boot_table.sh checks the same on vcan)
wmr_add_pytest(hal_boot_table_matches_fake_bus_log FILE ${CMAKE_CURRENT_SOURCE_DIR}/test_boot_table.py
  PYTHON ${_wmr_venv_py} LABELS unit hal ARGS -k "not test_other_log_differs" --boot-log ${_wmr_fake_log})
wmr_add_pytest(hal_boot_table_fixed_extra_matches_fake_bus_log FILE ${CMAKE_CURRENT_SOURCE_DIR}/test_boot_table.py
  PYTHON ${_wmr_venv_py} LABELS unit hal ARGS -k "not test_other_log_differs" --boot-log ${_wmr_fixed_log} --fixed --extra)
# ... and a log that differs from the table is caught: the fixed-mapping log is
# not the default table, first at a fixed-mapping row (an item that passes)
wmr_add_pytest(hal_boot_table_rejects_other_log
  FILE ${CMAKE_CURRENT_SOURCE_DIR}/test_boot_table.py::test_other_log_differs
  PYTHON ${_wmr_venv_py} LABELS unit hal ARGS --other-log ${_wmr_fixed_log})
set_tests_properties(hal_dbc_decodes_fake_bus_log hal_boot_table_matches_fake_bus_log
  hal_boot_table_fixed_extra_matches_fake_bus_log hal_boot_table_rejects_other_log
  PROPERTIES FIXTURES_REQUIRED wmr_fake_bus_log)
# ... and the decoder does reject what the DBC does not know (the bad line named)
foreach(bad unknown_id wrong_length)
  wmr_add_pytest(hal_dbc_rejects_${bad} FILE ${CMAKE_CURRENT_SOURCE_DIR}/test_candump_dbc.py
    PYTHON ${_wmr_venv_py} LABELS unit hal ARGS -k "test_decoder_rejects and ${bad}")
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
