# tests/lcm: the logger (firmware/src/log), the message types (lcmtypes/), the
# log tool and lcm-spy launcher (tools/). docs/logging.md.
if(NOT TARGET wmr_log)
  return()
endif()

wmr_add_gtest(test_log_ring SOURCES test_log_ring.cpp LIBS wmr_log_ring Threads::Threads LABELS lcm)
wmr_add_gtest(test_logger SOURCES test_logger.cpp LIBS wmr_log wmr_lcmtypes_c wmr_io LABELS lcm)

# A stand-in control loop publishing synthetic records through wmr_log (for
# the end-to-end tests before/besides the real controller, and the benchmark).
add_executable(wmr_fake_loop fake_loop.c)
target_link_libraries(wmr_fake_loop PRIVATE wmr_log wmr_io m)
target_compile_definitions(wmr_fake_loop PRIVATE _DEFAULT_SOURCE)
wmr_warnings(wmr_fake_loop)

# The Python-driven tests below start the programs themselves (no emulator in
# between) and need the host's lcm-logger, netns and Xvfb: native builds only.
# The aarch64 cross-build runs the GoogleTest suites here under qemu-user.
if(NOT CMAKE_CROSSCOMPILING)
# End to end over UDP multicast in a private network namespace, recorded by the
# real lcm-logger, decoded with the generated Python types (test_lcm_logger_e2e.py;
# its options: conftest.py here).
set(WMR_LCM_ARTEFACTS ${CMAKE_BINARY_DIR}/artefacts/lcm)
wmr_add_pytest(lcm_logger_e2e_fake_loop FILE ${CMAKE_CURRENT_SOURCE_DIR}/test_lcm_logger_e2e.py
               LABELS "lcm;netns" TIMEOUT 120
               ARGS --loop $<TARGET_FILE:wmr_fake_loop> --config ${WMR_CONFIG_DIR}/default.ini
                    --source-dir ${CMAKE_SOURCE_DIR} --types ${WMR_LCM_PYTHON_DIR}
                    --duration 5 --artefacts ${WMR_LCM_ARTEFACTS}/e2e_fake_loop)
set_tests_properties(lcm_logger_e2e_fake_loop PROPERTIES RUN_SERIAL ON)

# The same with the real controller (firmware/src/app) on its ideal HAL, the
# paper's path, real time (--rt), at 200 Hz (controller_200hz.ini says why),
# to the end of the run; the goal is the plan's.
if(TARGET wmr-controller)
  wmr_add_pytest(lcm_logger_e2e_controller FILE ${CMAKE_CURRENT_SOURCE_DIR}/test_lcm_logger_e2e.py
    LABELS "lcm;netns" TIMEOUT 180
    ARGS --loop $<TARGET_FILE:wmr-controller> --loop-args "--plan builtin:paper --hal ideal --rt"
         --config ${CMAKE_CURRENT_SOURCE_DIR}/controller_200hz.ini --duration 0
         --source-dir ${CMAKE_SOURCE_DIR} --types ${WMR_LCM_PYTHON_DIR}
         --goal-key goal_pose
         --summary-map "final_pose_est=final_pose_f,goal_pose=goal_pose_f,final_position_error_est_m=final_position_error_m,overruns=loop_overruns,wake_latency_ns.min=wake_latency_min_ns,wake_latency_ns.mean=wake_latency_mean_ns,wake_latency_ns.max=wake_latency_max_ns,rate_hz=loop_rate_hz,mode=scaling_mode"
         --tolerance "wake_latency_ns.mean=0.05"
         --artefacts ${WMR_LCM_ARTEFACTS}/e2e_controller)
  set_tests_properties(lcm_logger_e2e_controller PROPERTIES RUN_SERIAL ON)
endif()

# The real controller killed with SIGKILL mid-run: its file:// log reads back
# to the last flush, ending on an event boundary (test_controller_sigkill.py).
if(TARGET wmr-controller)
  wmr_add_pytest(lcm_controller_sigkill FILE ${CMAKE_CURRENT_SOURCE_DIR}/test_controller_sigkill.py
    LABELS "lcm" TIMEOUT 60
    ARGS --controller $<TARGET_FILE:wmr-controller> --source-dir ${CMAKE_SOURCE_DIR}
         --types ${WMR_LCM_PYTHON_DIR} --run-s 2.5 --flush-s 0.1)
endif()

# lcm-spy through tools/lcm-spy under Xvfb in a private netns while the
# controller (ideal HAL; the fake loop where there is no controller) publishes;
# artefact: build/<dir>/artefacts/lcm/lcm-spy.png (test_lcm_spy_xvfb.py).
if(WMR_LCM_JAR)
  if(TARGET wmr-controller)
    set(spy_pub $<TARGET_FILE:wmr-controller>)
    set(spy_pub_args "--plan builtin:paper --hal ideal --duration 60")
  else()
    set(spy_pub $<TARGET_FILE:wmr_fake_loop>)
    set(spy_pub_args "--duration 60")
  endif()
  wmr_add_pytest(lcm_spy_xvfb FILE ${CMAKE_CURRENT_SOURCE_DIR}/test_lcm_spy_xvfb.py
    LABELS "lcm;netns;gui" TIMEOUT 180
    ARGS --publisher ${spy_pub} --publisher-args ${spy_pub_args}
         --source-dir ${CMAKE_SOURCE_DIR} --jar ${WMR_LCM_JAR}
         --png ${WMR_LCM_ARTEFACTS}/lcm-spy.png)
  set_tests_properties(lcm_spy_xvfb PROPERTIES RUN_SERIAL ON)
endif()

endif()  # NOT CMAKE_CROSSCOMPILING

# Benchmark (not a test): ns per hand-off, loop latency with/without logging.
# Instructions: see the callgrind command at the top of bench_log.cpp.
add_executable(bench_log bench_log.cpp)
target_link_libraries(bench_log PRIVATE wmr_log wmr_io)
wmr_warnings(bench_log)

# The real controller's log when operators make mistakes (test_controller_log.cpp).
if(TARGET wmr-controller)
  # both start the controller through the shell, under a cross-build
  # (qemu-user) with the emulator (wmr_define_program)
  wmr_add_gtest(test_controller_log SOURCES test_controller_log.cpp LIBS wmr_log wmr_lcmtypes_c LABELS lcm)
  wmr_define_program(test_controller_log WMR_CONTROLLER_EXE wmr-controller)
  # stopped by a signal (test_controller_stop.cpp)
  wmr_add_gtest(test_controller_stop SOURCES test_controller_stop.cpp LIBS wmr_log wmr_lcmtypes_c LABELS lcm)
  wmr_define_program(test_controller_stop WMR_CONTROLLER_EXE wmr-controller)
endif()
