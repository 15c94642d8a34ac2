cmake_minimum_required(VERSION 3.25)
project(wmr_controller VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Torque-limited path tracking for a four-wheeled 2-d.o.f. mobile robot (Kim & Moon 2003)")

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(WmrWarnings)
include(CTest)

option(WMR_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(WMR_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
include(WmrFuzz)

# Where tests and tools find the shipped configuration and the build's outputs.
set(WMR_CONFIG_DIR "${CMAKE_CURRENT_SOURCE_DIR}/config")

# The cross-build for the robot computer (preset aarch64) needs no simulator:
# firmware/, hal/, the LCM types and logger the controller links, what the
# robot itself runs of tools/ (the planner, wmr-cmd: tools/CMakeLists.txt) and
# their test suites (tests/CMakeLists.txt filters the folders by
# WMR_FIRMWARE_ONLY_TEST_DIRS).
option(WMR_FIRMWARE_ONLY "Build only what the robot runs and its tests (the aarch64 cross-build)" OFF)
set(WMR_FIRMWARE_ONLY_TEST_DIRS config model plan firmware hal fuzz lcm svc planner topp)

# The aarch64 cross-build's LCM: Debian's arm64 packages unpacked into the
# sysroot the toolchain file names (cmake/aarch64-linux-gnu.cmake), before
# lcmtypes/ looks for LCM. A robot without LCM can neither log nor be
# watched, so a failure stops the configure; -DWMR_ARM64_SYSROOT= builds
# without LCM on purpose.
if(CMAKE_CROSSCOMPILING AND WMR_ARM64_SYSROOT)
  execute_process(COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/arm64-sysroot ${WMR_ARM64_SYSROOT}
                  RESULT_VARIABLE _wmr_sysroot_rc)
  if(NOT _wmr_sysroot_rc EQUAL 0)
    message(FATAL_ERROR "tools/arm64-sysroot ${WMR_ARM64_SYSROOT} failed (exit ${_wmr_sysroot_rc}): "
                        "no LCM for the arm64 controller (configure with -DWMR_ARM64_SYSROOT= to build without it)")
  endif()
endif()

# In the order of the layers (docs/architecture.md): each folder finds the
# targets of those it depends on already defined.
add_subdirectory(firmware)            # the parameters, the core, io
add_subdirectory(hal)                 # on the parameters
add_subdirectory(lcmtypes)            # returns without LCM: no wmr_lcmtypes_c, no wmr_log
add_subdirectory(firmware/src/log)    # on the core, hal's record and decoders, lcmtypes
add_subdirectory(firmware/src/svc)    # command authentication: OpenSSL only
add_subdirectory(firmware/src/app)    # on all of the above
if(NOT WMR_FIRMWARE_ONLY)
  add_subdirectory(sim)
endif()
add_subdirectory(tools)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()

# cmake --install layout and the Debian packages (cmake/WmrInstall.cmake, docs/deploy.md).
include(WmrInstall)
