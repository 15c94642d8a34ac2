wmr_add_gtest(test_config SOURCES test_config.cpp LIBS wmr_io LABELS config)
