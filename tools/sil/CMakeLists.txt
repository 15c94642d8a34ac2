# tools/sil: the in-process SIL (wmr-sil), its benchmark, the experiments'
# driver script (run-experiments). Needs the firmware's step function
# (firmware/src/core/step.c) and the plant (sim/).
if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/../../firmware/src/core/step.c OR NOT TARGET wmr_plant)
  message(STATUS "tools/sil: step.c or wmr_plant missing; wmr-sil not built")
  return()
endif()

add_library(wmr_sil STATIC sil.cpp)
target_include_directories(wmr_sil PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(wmr_sil PUBLIC wmr_plant wmr_io wmr_core PRIVATE wmr_json)
wmr_warnings(wmr_sil)

add_executable(wmr-sil main.cpp)
target_link_libraries(wmr-sil PRIVATE wmr_sil)
wmr_warnings(wmr-sil)

add_executable(bench_sil bench_sil.cpp)
target_link_libraries(bench_sil PRIVATE wmr_sil)
wmr_warnings(bench_sil)
