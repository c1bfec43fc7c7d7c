# A program of someone else's that links the installed Spindrift: find_package and one target.
cmake_minimum_required(VERSION 3.18)
project(spindrift_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(Spindrift 0.1 REQUIRED)
add_executable(step_scene step_scene.cpp)
target_link_libraries(step_scene PRIVATE Spindrift::spindrift)
