# tests/fuzz: libFuzzer targets for every decoder of outside input, and the
# CTest tests that replay their corpora with the normal compiler.
#   plan           wmr_plan_parse / wmr_plan_peek_header (plan files)
#   config         wmr_config_parse (INI configuration)
#   canopen        the CAN frame codecs: NMT, SYNC, heartbeat, EMCY, SDO, PDOs, error frames
#   cia402_master  the CiA 402 master fed by the bus (the receive side of the CAN HAL)
#   plan_cli       wmr-plan's command line (parse_cli, tools/planner/src/cli.cpp)
#   cli            wmr-controller's command line (firmware/src/app/cli.c)
# Corpora: corpus/<target>/ (seeds from fuzz_make_seeds, plus every crash and
# find of the fuzzer; tools/run-fuzz). Fuzzing itself: WMR_FUZZ=ON with clang
# (cmake/WmrFuzz.cmake), tools/run-fuzz.
set(WMR_FUZZ_LIBS_plan wmr_io)
set(WMR_FUZZ_LIBS_config wmr_io)
set(WMR_FUZZ_LIBS_canopen wmr_cia402)
set(WMR_FUZZ_LIBS_cia402_master wmr_cia402 wmr_io)
set(WMR_FUZZ_LIBS_cli wmr_cli)
set(WMR_FUZZ_TARGETS plan config canopen cia402_master cli)
# plan_cli: wmr-plan's command line (tools/planner/src/cli.cpp, no Eigen); the
# firmware-only fuzz build has no tools/, so the unit is built here then.
if(NOT TARGET wmr_plan_cli)
  add_library(wmr_plan_cli STATIC ${CMAKE_SOURCE_DIR}/tools/planner/src/cli.cpp)
  target_include_directories(wmr_plan_cli PUBLIC ${CMAKE_SOURCE_DIR}/tools/planner/include)
  target_link_libraries(wmr_plan_cli PUBLIC wmr_core)
  wmr_warnings(wmr_plan_cli)
endif()
set(WMR_FUZZ_LIBS_plan_cli wmr_plan_cli)
list(APPEND WMR_FUZZ_TARGETS plan_cli)

foreach(t ${WMR_FUZZ_TARGETS})
  add_executable(replay_${t} fuzz_${t}.cpp fuzz_common.cpp replay_main.cpp)
  target_include_directories(replay_${t} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(replay_${t} PRIVATE ${WMR_FUZZ_LIBS_${t}})
  wmr_warnings(replay_${t})
  add_test(NAME fuzz_corpus_${t} COMMAND replay_${t} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t})
  set_tests_properties(fuzz_corpus_${t} PROPERTIES LABELS "unit;fuzz")

  if(WMR_FUZZ)
    add_executable(fuzz_${t} fuzz_${t}.cpp fuzz_common.cpp)
    target_include_directories(fuzz_${t} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(fuzz_${t} PRIVATE ${WMR_FUZZ_LIBS_${t}})
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
    wmr_warnings(fuzz_${t})
  endif()
endforeach()

# The seed generator (not a test): fuzz_make_seeds tests/fuzz/corpus
add_executable(fuzz_make_seeds make_seeds.cpp)
target_include_directories(fuzz_make_seeds PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(fuzz_make_seeds PRIVATE wmr_cia402 wmr_io wmr_core)
target_compile_definitions(fuzz_make_seeds PRIVATE WMR_CONFIG_DIR="${WMR_CONFIG_DIR}")
wmr_warnings(fuzz_make_seeds)
