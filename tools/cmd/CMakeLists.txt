# tools/cmd: wmr-cmd, the operator's tool of the service mode (docs/service.md):
# the command line (cmd_args.c), the auth library (firmware/src/svc), the plan
# reader (io) for RUN_PLAN's CRC-32, and LCM. Also in the robot's aarch64
# build (its LCM: tools/arm64-sysroot).
if(NOT TARGET wmr_auth OR NOT TARGET wmr_lcmtypes_c)
  message(STATUS "tools/cmd: no wmr_auth (OpenSSL) or no LCM types: no wmr-cmd")
  return()
endif()
add_executable(wmr-cmd wmr_cmd.c cmd_args.c)
target_link_libraries(wmr-cmd PRIVATE wmr_auth wmr_io wmr_lcmtypes_c m)
wmr_warnings(wmr-cmd)
