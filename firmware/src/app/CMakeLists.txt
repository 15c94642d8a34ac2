# firmware/src/app: the control-loop program wmr-controller and its in-process
# "ideal" HAL backend (library wmr_hal_ideal, also used by tests/firmware).
add_library(wmr_hal_ideal STATIC hal_ideal.c)
target_include_directories(wmr_hal_ideal PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(wmr_hal_ideal PUBLIC wmr_hal_api wmr_core m)
wmr_warnings(wmr_hal_ideal)

# The body of one control cycle (HAL read -> step -> HAL write): the loop
# program's, and the tests' (tests/firmware run it against the ideal HAL).
add_library(wmr_loop STATIC loop.c)
target_include_directories(wmr_loop PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(wmr_loop PUBLIC wmr_hal_api wmr_core)
wmr_warnings(wmr_loop)

# The command line of wmr-controller (no file I/O: also the fuzz target's).
add_library(wmr_cli STATIC cli.c)
target_include_directories(wmr_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(wmr_cli PUBLIC wmr_core m)
wmr_warnings(wmr_cli)

find_package(Threads REQUIRED)
add_executable(wmr-controller main.c file_guard.c run_marker.c)
target_link_libraries(wmr-controller PRIVATE wmr_cli wmr_loop wmr_hal_ideal wmr_io wmr_core Threads::Threads m)
wmr_warnings(wmr-controller)

# The logger (firmware/src/log: needs LCM) and the SocketCAN HAL (hal/: Linux
# only), both configured before us: linked where they exist.
if(TARGET wmr_log)
  target_link_libraries(wmr-controller PRIVATE wmr_log)
  target_compile_definitions(wmr-controller PRIVATE WMR_HAVE_LOG=1)
endif()
if(TARGET wmr_hal_socketcan)
  target_link_libraries(wmr-controller PRIVATE wmr_hal_socketcan)
  target_compile_definitions(wmr-controller PRIVATE WMR_HAVE_SOCKETCAN=1)
endif()
