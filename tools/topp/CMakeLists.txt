# tools/topp: time-optimal path parameterisation under the drive-torque limits
# (docs/time-optimal.md). Used by the planner (tools/planner).
add_library(wmr_topp STATIC src/topp.cpp)
target_include_directories(wmr_topp PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
wmr_warnings(wmr_topp)

# Benchmark (not a CTest test): solver time at 1,000 and 10,000 samples.
add_executable(bench_topp bench/bench_topp.cpp)
target_link_libraries(bench_topp PRIVATE wmr_topp)
wmr_warnings(bench_topp)
target_include_directories(bench_topp PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/testing)
