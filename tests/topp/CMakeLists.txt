wmr_add_gtest(test_topp SOURCES test_topp.cpp LIBS wmr_topp LABELS topp)
target_include_directories(test_topp PRIVATE ${CMAKE_SOURCE_DIR}/tools/topp/testing)
