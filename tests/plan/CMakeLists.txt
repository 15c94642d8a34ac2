wmr_add_gtest(test_plan SOURCES test_plan.cpp LIBS wmr_io LABELS plan)
