# The vcan suite: one CTest test that runs every tests/vcan/cases/*.sh
# (globbed when the test runs, so adding a case needs no change here) where
# vcan interfaces are up: in one tools/vcan-vm guest where the host kernel has
# no CAN, directly where it has. docs/vcan.md describes the case contract.
add_test(NAME vcan_suite
  COMMAND ${PROJECT_SOURCE_DIR}/tools/vcan-suite
          --build-dir ${CMAKE_BINARY_DIR} --source-dir ${PROJECT_SOURCE_DIR})
# The guest takes both cores for a while: run alone. The suite enforces its
# own per-case timeouts; this bound is only the last resort.
set_tests_properties(vcan_suite PROPERTIES LABELS "vcan" RUN_SERIAL TRUE TIMEOUT 3600)

# The fault campaign's judge on synthetic candump logs, without a bus: each
# row's pass and fail cases (tools/fault-campaign --selftest; docs/faults.md).
add_test(NAME fault_campaign_selftest COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tools/fault-campaign --selftest)
set_tests_properties(fault_campaign_selftest PROPERTIES LABELS "unit;faults")
