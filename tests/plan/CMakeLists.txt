wmr_add_gtest(test_plan SOURCES test_plan.cpp LIBS wmr_io LABELS plan)
wmr_add_gtest(test_plan_reject SOURCES test_plan_reject.cpp LIBS wmr_io LABELS plan)
wmr_add_gtest(test_plan_fields SOURCES test_plan_fields.cpp LIBS wmr_io LABELS plan)
wmr_add_gtest(test_plan_fuzz SOURCES test_plan_fuzz.cpp LIBS wmr_io LABELS "plan;fuzz")
# Benchmark, not a test: build/<dir>/tests/plan/bench_plan_parse
add_executable(bench_plan_parse bench_plan_parse.cpp)
target_link_libraries(bench_plan_parse PRIVATE wmr_io)
target_include_directories(bench_plan_parse PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../common)
wmr_warnings(bench_plan_parse)
