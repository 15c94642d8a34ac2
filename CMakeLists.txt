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

# Where tests and tools find the shipped configuration and the build's outputs.
set(WMR_CONFIG_DIR "${CMAKE_CURRENT_SOURCE_DIR}/config")

add_subdirectory(firmware)
add_subdirectory(hal)
add_subdirectory(sim)
add_subdirectory(lcmtypes)
add_subdirectory(tools)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
