wmr_add_gtest(test_kinematics SOURCES test_kinematics.cpp LIBS wmr_io LABELS model)
wmr_add_gtest(test_controllability SOURCES test_controllability.cpp LIBS wmr_io LABELS model)
