# Plant simulator tests (sim/).
wmr_add_gtest(test_plant SOURCES test_plant.cpp LIBS wmr_plant wmr_io LABELS sim)
target_compile_definitions(test_plant PRIVATE WMR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
