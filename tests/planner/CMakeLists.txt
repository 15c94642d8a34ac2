# tools/planner: inverse dynamics, path and tables, eta, the wmr-plan command.
wmr_add_gtest(test_planner_model SOURCES test_planner_model.cpp LIBS wmr_planner wmr_io LABELS planner)
wmr_add_gtest(test_planner_plan SOURCES test_planner_plan.cpp LIBS wmr_planner wmr_io LABELS planner)
# it forks and execs wmr-plan itself: native builds only (qemu-user hangs in fork)
if(NOT CMAKE_CROSSCOMPILING)
  wmr_add_gtest(test_planner_cli SOURCES test_planner_cli.cpp LIBS wmr_plan_cli wmr_io LABELS planner)
  target_compile_definitions(test_planner_cli PRIVATE WMR_PLAN_EXE="$<TARGET_FILE:wmr-plan>")
  add_dependencies(test_planner_cli wmr-plan)
endif()
wmr_add_gtest(test_json SOURCES test_json.cpp LIBS wmr_json LABELS planner)
# the brute-force time-optimal reference of tests/topp, on the planner's rows
target_include_directories(test_planner_plan PRIVATE ${CMAKE_SOURCE_DIR}/tests/topp ${CMAKE_SOURCE_DIR}/tools/topp/testing)
