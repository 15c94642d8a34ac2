# The dependency rules of docs/architecture.md, on every #include of the
# layers (tests/arch/check_includes.py), and the check's own test: a wrong
# include in each layer is caught.
add_test(NAME arch_includes
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_includes.py --source-dir ${CMAKE_SOURCE_DIR})
add_test(NAME arch_includes_selftest
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_includes.py --source-dir ${CMAKE_SOURCE_DIR} --selftest)
set_tests_properties(arch_includes arch_includes_selftest PROPERTIES LABELS "unit;arch")
