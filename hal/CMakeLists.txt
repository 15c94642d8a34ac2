# hal/: HAL interface (include/wmr/hal.h) and backends. See docs/architecture.md and docs/can.md.
add_library(wmr_hal_api INTERFACE)
target_include_directories(wmr_hal_api INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wmr_hal_api INTERFACE wmr_params)  # wmr/params.h only (docs/architecture.md)

# Pure CiA 402 master and CANopen codecs (no I/O, no clock), plus the backend
# that runs the master over any CAN port (wmr/cia402_master.h).
add_library(wmr_cia402 STATIC
  src/canopen_codec.c
  src/cia402_master.c
  src/cia402_hal.c)
target_link_libraries(wmr_cia402 PUBLIC wmr_hal_api m)
wmr_warnings(wmr_cia402)

# SocketCAN backend (Linux only): wmr/hal_socketcan.h.
if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  add_library(wmr_hal_socketcan STATIC src/socketcan.c)
  target_link_libraries(wmr_hal_socketcan PUBLIC wmr_cia402)
  wmr_warnings(wmr_hal_socketcan)
endif()

# wmr-can-master: the master without the controller (vcan cases, drive bring-up).
if(TARGET wmr_hal_socketcan AND TARGET wmr_io)
  add_executable(wmr-can-master cli/wmr_can_master.c)
  target_link_libraries(wmr-can-master PRIVATE wmr_hal_socketcan wmr_io)
  wmr_warnings(wmr-can-master)
endif()
