# lcmtypes/: the LCM message types of package `wmr` (docs/logging.md). The build
# generates, from every *.lcm here:
#   C       -> library wmr_lcmtypes_c (linked into firmware/src/log's wmr_log)
#   Java    -> ${WMR_LCM_JAR} (build/<dir>/lcmtypes/wmr_lcmtypes.jar, for tools/lcm-spy)
#   Python  -> ${WMR_LCM_PYTHON_DIR}/wmr/*.py (build/<dir>/lcmtypes/python, for tools/logtool)
# Needs liblcm-dev + libglib2.0-dev (pkg-config lcm), liblcm-bin (lcm-gen) and,
# for the jar, liblcm-java + a JDK (tools/debian-packages.txt). Without LCM the
# targets are absent and users of them test `if(TARGET ...)`.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LCM IMPORTED_TARGET GLOBAL lcm)
find_program(WMR_LCM_GEN lcm-gen)
if(NOT LCM_FOUND OR NOT WMR_LCM_GEN)
  message(STATUS "lcmtypes: LCM not found (liblcm-dev, liblcm-bin): no wmr_lcmtypes_c, no wmr_log")
  return()
endif()

file(GLOB WMR_LCM_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.lcm)
list(SORT WMR_LCM_FILES)

set(gen_c_dir ${CMAKE_CURRENT_BINARY_DIR}/c)
set(gen_py_dir ${CMAKE_CURRENT_BINARY_DIR}/python)
set(gen_java_dir ${CMAKE_CURRENT_BINARY_DIR}/java)
set(WMR_LCM_PYTHON_DIR ${gen_py_dir} CACHE INTERNAL "generated Python LCM types (package wmr)")

set(c_sources)
set(c_headers)
set(py_files ${gen_py_dir}/wmr/__init__.py)
set(java_files)
foreach(f ${WMR_LCM_FILES})
  get_filename_component(t ${f} NAME_WE)
  list(APPEND c_sources ${gen_c_dir}/wmr_${t}.c)
  list(APPEND c_headers ${gen_c_dir}/wmr_${t}.h)
  list(APPEND py_files ${gen_py_dir}/wmr/${t}.py)
  list(APPEND java_files ${gen_java_dir}/src/wmr/${t}.java)
endforeach()

# C: one command for all types (lcm-gen writes every file it is given).
add_custom_command(
  OUTPUT ${c_sources} ${c_headers}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${gen_c_dir}
  COMMAND ${WMR_LCM_GEN} -c --c-cpath ${gen_c_dir} --c-hpath ${gen_c_dir} ${WMR_LCM_FILES}
  DEPENDS ${WMR_LCM_FILES}
  COMMENT "lcm-gen -c: wmr types"
  VERBATIM)
add_library(wmr_lcmtypes_c STATIC ${c_sources})
target_include_directories(wmr_lcmtypes_c SYSTEM PUBLIC ${gen_c_dir})
target_link_libraries(wmr_lcmtypes_c PUBLIC PkgConfig::LCM)
wmr_warnings(wmr_lcmtypes_c)
# lcm-gen 1.3.1's C output (not ours, regenerated each build) trips these; the
# headers it includes from our code are clean, so only its .c files relax them.
target_compile_options(wmr_lcmtypes_c PRIVATE
  -Wno-pedantic -Wno-sign-conversion -Wno-format -Wno-unused-parameter -Wno-format-nonliteral)
set_target_properties(wmr_lcmtypes_c PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Python: for tools/logtool and the tests.
add_custom_command(
  OUTPUT ${py_files}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${gen_py_dir}
  COMMAND ${WMR_LCM_GEN} -p --ppath ${gen_py_dir} ${WMR_LCM_FILES}
  DEPENDS ${WMR_LCM_FILES}
  COMMENT "lcm-gen -p: wmr types"
  VERBATIM)
add_custom_target(wmr_lcmtypes_python ALL DEPENDS ${py_files})

# Java: the jar lcm-spy loads (tools/lcm-spy puts it on the classpath).
find_package(Java COMPONENTS Development)
set(WMR_LCM_JAVA_JAR /usr/share/java/lcm.jar CACHE FILEPATH "LCM's Java runtime (liblcm-java)")
if(Java_FOUND AND EXISTS ${WMR_LCM_JAVA_JAR})
  set(WMR_LCM_JAR ${CMAKE_CURRENT_BINARY_DIR}/wmr_lcmtypes.jar CACHE INTERNAL "generated Java LCM types")
  add_custom_command(
    OUTPUT ${WMR_LCM_JAR}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${gen_java_dir}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${gen_java_dir}/src ${gen_java_dir}/classes
    COMMAND ${WMR_LCM_GEN} -j --jpath ${gen_java_dir}/src ${WMR_LCM_FILES}
    COMMAND ${Java_JAVAC_EXECUTABLE} -nowarn -encoding UTF-8 --release 11 -cp ${WMR_LCM_JAVA_JAR}
            -d ${gen_java_dir}/classes ${java_files}
    COMMAND ${Java_JAR_EXECUTABLE} cf ${WMR_LCM_JAR} -C ${gen_java_dir}/classes .
    DEPENDS ${WMR_LCM_FILES}
    COMMENT "lcm-gen -j + javac + jar: ${WMR_LCM_JAR}"
    VERBATIM)
  add_custom_target(wmr_lcmtypes_java ALL DEPENDS ${WMR_LCM_JAR})
else()
  message(STATUS "lcmtypes: no JDK or ${WMR_LCM_JAVA_JAR}: no wmr_lcmtypes.jar (lcm-spy shows raw bytes)")
endif()
