# sim/cia402: the simulated CiA 402 drives. The drive model (drive.cpp) is
# pure and unit-tested in-process (tests/hal/test_sim_drive); the server wires
# two of them to a SocketCAN interface and the plant (docs/can.md).
add_library(wmr_sim_cia402 STATIC drive.cpp)
target_include_directories(wmr_sim_cia402 PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_features(wmr_sim_cia402 PUBLIC cxx_std_17)
wmr_warnings(wmr_sim_cia402)

if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  add_executable(wmr-sim-drives server.cpp)
  target_link_libraries(wmr-sim-drives PRIVATE wmr_sim_cia402 wmr_plant wmr_io)
  wmr_warnings(wmr-sim-drives)
endif()
