# sim/: the plant simulator (C++17, Eigen). It depends on wmr/params.h only
# and wmr_params (parameters and what derives from them alone, never the
# firmware's model code: docs/sim.md, and
# tests/sim/test_plant_independence checks the includes).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

add_library(wmr_plant STATIC src/plant.cpp src/slip.cpp src/contact.cpp)
target_include_directories(wmr_plant PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                            ${CMAKE_CURRENT_SOURCE_DIR}/../firmware/include)
target_link_libraries(wmr_plant PUBLIC Eigen3::Eigen wmr_params)
target_compile_features(wmr_plant PUBLIC cxx_std_17)
wmr_warnings(wmr_plant)

# The simulated CiA 402 drives link wmr_plant.
add_subdirectory(cia402)
