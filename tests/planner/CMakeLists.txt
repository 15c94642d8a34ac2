# tools/planner: inverse dynamics, path and tables, eta, the wmr-plan command.
wmr_add_gtest(test_planner_model SOURCES test_planner_model.cpp LIBS wmr_planner wmr_io LABELS planner)
wmr_add_gtest(test_planner_plan SOURCES test_planner_plan.cpp LIBS wmr_planner wmr_io LABELS planner)
wmr_add_gtest(test_planner_cli SOURCES test_planner_cli.cpp LIBS wmr_plan_cli wmr_io LABELS planner)
target_compile_definitions(test_planner_cli PRIVATE WMR_PLAN_EXE="$<TARGET_FILE:wmr-plan>")
add_dependencies(test_planner_cli wmr-plan)
if(EXISTS ${CMAKE_SOURCE_DIR}/tools/topp/CMakeLists.txt)
  target_compile_definitions(test_planner_plan PRIVATE WMR_PLANNER_HAVE_TOPP=1)
endif()
