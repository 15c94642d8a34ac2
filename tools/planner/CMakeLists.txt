# tools/planner: the offline planner: the paper's inverse dynamics
# (docs/model.md), path and time law (docs/path.md), plan files (docs/planner.md).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

add_library(wmr_planner STATIC src/model.cpp src/path.cpp src/constraints.cpp src/planner.cpp)
target_include_directories(wmr_planner PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# with the time-optimal solver of tools/topp
target_link_libraries(wmr_planner PUBLIC Eigen3::Eigen wmr_core wmr_topp PRIVATE wmr_json)
wmr_warnings(wmr_planner)

# The command line, without Eigen, planning or writing: also built by
# tests/fuzz (fuzz_plan_cli) in the firmware-only fuzz build.
add_library(wmr_plan_cli STATIC src/cli.cpp)
target_include_directories(wmr_plan_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wmr_plan_cli PUBLIC wmr_core)
wmr_warnings(wmr_plan_cli)

add_executable(wmr-plan src/wmr_plan_main.cpp src/outputs.cpp)
target_link_libraries(wmr-plan PRIVATE wmr_plan_cli wmr_planner wmr_io)
wmr_warnings(wmr-plan)

# Benchmark (not a CTest test): planning the paper's path with 1 ms sampling.
add_executable(bench_planner bench/bench_planner.cpp)
target_link_libraries(bench_planner PRIVATE wmr_planner wmr_io)
target_compile_definitions(bench_planner PRIVATE WMR_CONFIG_DIR="${WMR_CONFIG_DIR}")
wmr_warnings(bench_planner)
