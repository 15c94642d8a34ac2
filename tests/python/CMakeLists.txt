# tools/python/wmr_tools.py, the module the Python tools and tests share: its
# plan reader on a plan of the real planner and on damaged copies, candump
# parsing, CAN_RAW frames, LCM logs, processes.
if(TARGET wmr-plan)
  wmr_add_pytest(python_wmr_tools FILE ${CMAKE_CURRENT_SOURCE_DIR}/test_wmr_tools.py LABELS unit TIMEOUT 120
                 ARGS --plan-tool $<TARGET_FILE:wmr-plan> --config-dir ${WMR_CONFIG_DIR}
                      --work ${CMAKE_CURRENT_BINARY_DIR}/wmr_tools)
endif()
