# tests/hal: CANopen codecs, the pure CiA 402 master against a fake bus, the
# HAL backend over an in-process port, and the DBC against a candump log.
wmr_add_gtest(test_canopen_codec SOURCES test_canopen_codec.cpp LIBS wmr_cia402 LABELS hal)
wmr_add_gtest(test_cia402_master SOURCES test_cia402_master.cpp LIBS wmr_cia402 wmr_io LABELS hal)
wmr_add_gtest(test_cia402_hal SOURCES test_cia402_hal.cpp LIBS wmr_cia402 wmr_io LABELS hal)
set_tests_properties(test_cia402_master PROPERTIES
  ENVIRONMENT "WMR_CANDUMP_LOG=${CMAKE_CURRENT_BINARY_DIR}/fake_bus_candump.log")
