# firmware/: the control core (pure C11, no heap, no I/O, no OS header) and the
# programs around it that do the wiring.

# The control core: every .c under src/core. It may include only the C
# standard library's <math.h>, <string.h>, <stdint.h>, <stddef.h>, <stdbool.h>,
# <float.h>, <limits.h>, <errno.h>, <stdio.h> (snprintf of error messages) and
# the project's headers in include/wmr. tests/arch/check_includes.py checks this.
file(GLOB WMR_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/core/*.c)
add_library(wmr_core STATIC ${WMR_CORE_SOURCES})
target_include_directories(wmr_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wmr_core PUBLIC m)
wmr_warnings(wmr_core)

# Boundary code with I/O: configuration files (inih) and plan files.
find_package(PkgConfig REQUIRED)
pkg_check_modules(INIH REQUIRED IMPORTED_TARGET inih)
file(GLOB WMR_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/io/*.c)
add_library(wmr_io STATIC ${WMR_IO_SOURCES})
target_link_libraries(wmr_io PUBLIC wmr_core PRIVATE PkgConfig::INIH)
wmr_warnings(wmr_io)

# Programs and libraries around the core, each in a subfolder of src/ with its
# own CMakeLists.txt: src/log (cycle-record ring and LCM logger), src/app (the
# control-loop program). log comes first: app links it.
foreach(sub log app)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/${sub}/CMakeLists.txt)
    add_subdirectory(src/${sub})
  endif()
endforeach()
