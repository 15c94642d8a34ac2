# tests/firmware: the step function and the loop program.
set(WMR_FW_TEST_LIBS wmr_loop wmr_hal_ideal wmr_io wmr_core)
wmr_add_gtest(test_odometry SOURCES test_odometry.cpp LIBS ${WMR_FW_TEST_LIBS} LABELS firmware)
wmr_add_gtest(test_step_pd SOURCES test_pd.cpp LIBS ${WMR_FW_TEST_LIBS} LABELS firmware)
wmr_add_gtest(test_step_scaler SOURCES test_scaler.cpp LIBS ${WMR_FW_TEST_LIBS} LABELS firmware)
wmr_add_gtest(test_preview SOURCES test_preview.cpp LIBS ${WMR_FW_TEST_LIBS} LABELS firmware)
wmr_add_gtest(test_step_safety SOURCES test_safety.cpp LIBS ${WMR_FW_TEST_LIBS} LABELS firmware)
wmr_add_gtest(test_step_closed_loop SOURCES test_closed_loop.cpp LIBS ${WMR_FW_TEST_LIBS} LABELS firmware)
wmr_add_gtest(test_step_plan_size SOURCES test_plan_size.cpp LIBS ${WMR_FW_TEST_LIBS} LABELS firmware)
wmr_add_gtest(test_step_late_cycles SOURCES test_late_cycles.cpp LIBS ${WMR_FW_TEST_LIBS} LABELS firmware)
wmr_add_gtest(test_hal_ideal SOURCES test_hal_ideal.cpp LIBS ${WMR_FW_TEST_LIBS} LABELS firmware)

# Benchmark: ns and heap allocations per step (malloc & co. wrapped at link
# time). `bench_step` prints figures; `bench_step --check` also asserts zero
# allocations and is the CTest test. Instruction count:
#   valgrind --tool=callgrind --toggle-collect=bench_measured_steps build/release/tests/firmware/bench_step --callgrind [MODE]
#   instructions per step = "Collected" / the printed steps per run
add_executable(bench_step bench_step.c)
target_link_libraries(bench_step PRIVATE wmr_hal_ideal wmr_io wmr_core m)
target_link_options(bench_step PRIVATE -Wl,--wrap=malloc -Wl,--wrap=calloc -Wl,--wrap=realloc -Wl,--wrap=free)
wmr_warnings(bench_step)
add_test(NAME bench_step_no_alloc COMMAND bench_step --check)
set_tests_properties(bench_step_no_alloc PROPERTIES LABELS "unit;firmware")

if(TARGET wmr-controller)
  add_test(NAME wmr_controller_ideal_run
           COMMAND wmr-controller --config ${WMR_CONFIG_DIR}/default.ini --plan builtin:paper
                   --hal ideal --free-run --no-log --summary-json ${CMAKE_CURRENT_BINARY_DIR}/summary.json)
  set_tests_properties(wmr_controller_ideal_run PROPERTIES LABELS "unit;firmware" TIMEOUT 120)
endif()

# The loop program on a real plan of the planner (tools/planner), the paper's
# scenario, in every mode, against the ideal plant: final error < 1 mm, no
# saturation in the guarded modes, and the time-optimal run >= 15 % shorter
# than the paper-eta run (tests/firmware/test_planner_runs.py reads the summaries).
if(TARGET wmr-controller AND TARGET wmr-plan AND NOT CMAKE_CROSSCOMPILING) # runs the programs itself
  wmr_add_pytest(wmr_controller_planner_plan FILE ${CMAKE_CURRENT_SOURCE_DIR}/test_planner_runs.py
                 LABELS "unit;firmware" TIMEOUT 300
                 ARGS --plan-tool $<TARGET_FILE:wmr-plan> --controller $<TARGET_FILE:wmr-controller>
                      --config ${WMR_CONFIG_DIR}/default.ini --work ${CMAKE_CURRENT_BINARY_DIR}/planner_runs)
endif()

# The program as an operator runs it: start-up refusals and end-of-run checks
# (test_controller_cli.cpp).
if(TARGET wmr-controller)
  wmr_add_gtest(test_controller_cli SOURCES test_controller_cli.cpp LIBS ${WMR_FW_TEST_LIBS} LABELS firmware)
  wmr_define_program(test_controller_cli WMR_CONTROLLER_EXE wmr-controller)
endif()
