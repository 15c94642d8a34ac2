# CTest suites, one folder per area; each folder's CMakeLists.txt adds its tests.
find_package(GTest REQUIRED)
include(GoogleTest)

# wmr_add_gtest(name SOURCES... LIBS...): a GoogleTest executable registered as one CTest test.
function(wmr_add_gtest name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../common)
  target_compile_definitions(${name} PRIVATE WMR_CONFIG_DIR="${WMR_CONFIG_DIR}")
  wmr_warnings(${name})
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES LABELS "unit;${T_LABELS}")
endfunction()

# wmr_define_program(test MACRO target): defines MACRO in test as the command
# that starts target through the shell: the program's path, behind the
# emulator (qemu-user) in a cross-build; and builds target before test.
function(wmr_define_program test macro target)
  set(emu "")
  if(CMAKE_CROSSCOMPILING_EMULATOR)
    list(JOIN CMAKE_CROSSCOMPILING_EMULATOR " " emu)
    string(APPEND emu " ")
  endif()
  target_compile_definitions(${test} PRIVATE ${macro}="${emu}$<TARGET_FILE:${target}>")
  add_dependencies(${test} ${target})
endfunction()

# wmr_add_pytest(name FILE file[::test] [LABELS...] [TIMEOUT s] [PYTHON exe] [ARGS...]):
# one CTest test that runs the Python tests selected by FILE under pytest
# (Debian's python3-pytest; PYTHON: another interpreter, e.g. the project's
# .venv for cantools), with tests/conftest.py's options in ARGS. -s: the tests'
# figures and tables stay in the CTest log; the seed is in pytest's header.
function(wmr_add_pytest name)
  cmake_parse_arguments(T "" "FILE;TIMEOUT;PYTHON" "LABELS;ARGS" ${ARGN})
  if(NOT T_PYTHON)
    set(T_PYTHON /usr/bin/python3)
  endif()
  add_test(NAME ${name} COMMAND ${T_PYTHON} -m pytest -s ${T_FILE} ${T_ARGS})
  set_tests_properties(${name} PROPERTIES LABELS "python;${T_LABELS}")
  if(T_TIMEOUT)
    set_tests_properties(${name} PROPERTIES TIMEOUT ${T_TIMEOUT})
  endif()
endfunction()

file(GLOB WMR_TEST_DIRS LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir ${WMR_TEST_DIRS})
  get_filename_component(_wmr_test_area ${dir} NAME)
  if(WMR_FIRMWARE_ONLY AND NOT _wmr_test_area IN_LIST WMR_FIRMWARE_ONLY_TEST_DIRS)
    continue()  # WMR_FIRMWARE_ONLY (top-level CMakeLists.txt): firmware/ and hal/ suites only
  endif()
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
