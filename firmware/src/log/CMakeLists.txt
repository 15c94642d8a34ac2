# firmware/src/log: the cycle-record ring and the LCM logger (library wmr_log,
# header wmr/logger.h). Needs LCM (lcmtypes/ generates wmr_lcmtypes_c from the
# same condition); without LCM there is no wmr_log and the loop program builds
# without logging (`if(TARGET wmr_log)`).
find_package(PkgConfig REQUIRED)
pkg_check_modules(WMR_LOG_LCM QUIET lcm)
find_program(WMR_LOG_LCM_GEN lcm-gen)
if(NOT WMR_LOG_LCM_FOUND OR NOT WMR_LOG_LCM_GEN)
  message(STATUS "firmware/src/log: LCM not found: no wmr_log")
  return()
endif()
find_package(Threads REQUIRED)

# The ring alone (no LCM): what the loop's hot path touches.
add_library(wmr_log_ring STATIC log_ring.c)
target_include_directories(wmr_log_ring PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wmr_log_ring PUBLIC wmr_hal_api wmr_core)  # record: wmr/step.h, wmr/hal.h
wmr_warnings(wmr_log_ring)

add_library(wmr_log STATIC logger.c)
target_include_directories(wmr_log PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# wmr_lcmtypes_c is defined later (lcmtypes/ is configured after firmware/);
# CMake resolves the name at generate time.
target_link_libraries(wmr_log PUBLIC wmr_log_ring PRIVATE wmr_lcmtypes_c Threads::Threads m)
wmr_warnings(wmr_log)
