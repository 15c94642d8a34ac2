# firmware/src/log: the cycle-record ring (library wmr_log_ring, no LCM) and
# the LCM logger (library wmr_log, header wmr/logger.h). docs/logging.md.
# wmr_log needs LCM and the types lcmtypes/ generates (wmr_lcmtypes_c, same
# condition as there); without them - or in the firmware-only cross-build,
# which has no lcmtypes/ - there is no wmr_log and the loop program builds
# without logging (`if(TARGET wmr_log)`).

# The ring alone: all that the loop's hot path touches.
add_library(wmr_log_ring STATIC log_ring.c)
target_include_directories(wmr_log_ring PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wmr_log_ring PUBLIC wmr_hal_api wmr_core)  # the record: wmr/step.h, wmr/hal.h
wmr_warnings(wmr_log_ring)

if(NOT TARGET wmr_lcmtypes_c)
  message(STATUS "firmware/src/log: no wmr_lcmtypes_c (no LCM, or the firmware-only build): no wmr_log")
  return()
endif()
find_package(Threads REQUIRED)

add_library(wmr_log STATIC logger.c)
target_include_directories(wmr_log PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wmr_log PUBLIC wmr_log_ring PRIVATE wmr_cia402 wmr_lcmtypes_c Threads::Threads m)  # wmr_cia402: the statusword decoder (hal/)
wmr_warnings(wmr_log)
