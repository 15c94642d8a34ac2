wmr_add_gtest(test_config SOURCES test_config.cpp LIBS wmr_io LABELS config)
target_compile_definitions(test_config PRIVATE WMR_TESTS_DIR="${PROJECT_SOURCE_DIR}/tests")

# The programs that read a configuration refuse a line too long for inih
# (wmr/config.h) and a directory as --config, each with the loader's message.
# Cross-built, the programs run under the emulator (cmake/aarch64-linux-gnu.cmake).
set(_long ${CMAKE_CURRENT_SOURCE_DIR}/data/long_comment.ini)
set(_long_msg "long_comment.ini:4: line is 214 bytes long; the longest line the INI parser reads whole is 197 bytes")
set(_dir_msg "${CMAKE_CURRENT_SOURCE_DIR}/data: is a directory, not a configuration file")
if(TARGET wmr-plan)
  add_test(NAME config_cli_plan_long_line
           COMMAND /bin/sh ${CMAKE_CURRENT_SOURCE_DIR}/expect_refused.sh 1 "${_long_msg}"
                   ${CMAKE_CROSSCOMPILING_EMULATOR} $<TARGET_FILE:wmr-plan> --config ${_long} --out ${CMAKE_CURRENT_BINARY_DIR}/never.bin)
  add_test(NAME config_cli_plan_directory
           COMMAND /bin/sh ${CMAKE_CURRENT_SOURCE_DIR}/expect_refused.sh 1 "${_dir_msg}"
                   ${CMAKE_CROSSCOMPILING_EMULATOR} $<TARGET_FILE:wmr-plan> --config ${CMAKE_CURRENT_SOURCE_DIR}/data
                   --out ${CMAKE_CURRENT_BINARY_DIR}/never.bin)
  set_tests_properties(config_cli_plan_long_line config_cli_plan_directory PROPERTIES LABELS "unit;config")
endif()
if(TARGET wmr-controller)
  add_test(NAME config_cli_controller_long_line
           COMMAND /bin/sh ${CMAKE_CURRENT_SOURCE_DIR}/expect_refused.sh 2 "${_long_msg}"
                   ${CMAKE_CROSSCOMPILING_EMULATOR} $<TARGET_FILE:wmr-controller> --config ${_long} --plan builtin:paper --no-log)
  add_test(NAME config_cli_controller_directory
           COMMAND /bin/sh ${CMAKE_CURRENT_SOURCE_DIR}/expect_refused.sh 2 "${_dir_msg}"
                   ${CMAKE_CROSSCOMPILING_EMULATOR} $<TARGET_FILE:wmr-controller> --config ${CMAKE_CURRENT_SOURCE_DIR}/data --plan builtin:paper --no-log)
  set_tests_properties(config_cli_controller_long_line config_cli_controller_directory PROPERTIES LABELS "unit;config")
endif()
