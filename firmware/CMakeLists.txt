# firmware/: the control core (pure C11, no heap, no I/O, no OS header) and the
# programs around it that do the wiring.

# The control core: every .c under src/core. It may include only the C
# standard library's <math.h>, <string.h>, <stdint.h>, <stddef.h>, <stdbool.h>,
# <float.h>, <limits.h>, <errno.h>, <stdio.h> (snprintf of error messages) and
# the project's headers in include/wmr. tests/arch/check_includes.py checks this.
# The parameters alone (wmr/params.h: the robot, controller, drive and loop
# settings, the scaling modes' names, the model hash): what hal/ and sim/ may use.
add_library(wmr_params STATIC src/core/params.c)
target_include_directories(wmr_params PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
wmr_warnings(wmr_params)

file(GLOB WMR_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/core/*.c)
list(REMOVE_ITEM WMR_CORE_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/core/params.c)
add_library(wmr_core STATIC ${WMR_CORE_SOURCES})
target_link_libraries(wmr_core PUBLIC wmr_params m)
wmr_warnings(wmr_core)

# Boundary code with I/O: configuration files (inih) and plan files.
find_package(PkgConfig REQUIRED)
pkg_check_modules(INIH REQUIRED IMPORTED_TARGET inih)
file(GLOB WMR_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/io/*.c)
add_library(wmr_io STATIC ${WMR_IO_SOURCES})
target_link_libraries(wmr_io PUBLIC wmr_core PRIVATE PkgConfig::INIH)
wmr_warnings(wmr_io)

# src/log (the cycle-record ring and the LCM logger) and src/app (the loop
# program) come after hal/ and lcmtypes/, from the top-level CMakeLists.txt.
