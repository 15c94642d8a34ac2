wmr_add_gtest(test_plan SOURCES test_plan.cpp LIBS wmr_io LABELS plan)
wmr_add_gtest(test_plan_reject SOURCES test_plan_reject.cpp LIBS wmr_io LABELS plan)
wmr_add_gtest(test_plan_fields SOURCES test_plan_fields.cpp LIBS wmr_io LABELS plan)
wmr_add_gtest(test_plan_fuzz SOURCES test_plan_fuzz.cpp LIBS wmr_io LABELS "plan;fuzz")
