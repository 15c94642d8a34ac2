# tools/json: the JSON writer of the C++ tools (header only, wmr/json.hpp).
add_library(wmr_json INTERFACE)
target_include_directories(wmr_json INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
