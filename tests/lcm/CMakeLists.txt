# tests/lcm: the logger (firmware/src/log), the message types (lcmtypes/), the
# log tool and lcm-spy launcher (tools/). docs/logging.md.
if(NOT TARGET wmr_log)
  return()
endif()

wmr_add_gtest(test_log_ring SOURCES test_log_ring.cpp LIBS wmr_log_ring Threads::Threads LABELS lcm)
wmr_add_gtest(test_logger SOURCES test_logger.cpp LIBS wmr_log wmr_lcmtypes_c wmr_io LABELS lcm)
