wmr_add_gtest(test_kinematics SOURCES test_kinematics.cpp LIBS wmr_io LABELS model)
wmr_add_gtest(test_controllability SOURCES test_controllability.cpp LIBS wmr_io LABELS model)
# The core's dependency rule (firmware/CMakeLists.txt, docs/architecture.md).
wmr_add_gtest(core_includes SOURCES test_core_includes.cpp LABELS model)
target_compile_definitions(core_includes PRIVATE WMR_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../..")
