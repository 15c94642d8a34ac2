# hal/: HAL interface (include/wmr/hal.h) and backends. See docs/architecture.md.
add_library(wmr_hal_api INTERFACE)
target_include_directories(wmr_hal_api INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wmr_hal_api INTERFACE wmr_core)
