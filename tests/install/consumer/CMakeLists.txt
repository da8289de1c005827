# A tiny project that uses an installed fmeanet through find_package, as a user's project would.
cmake_minimum_required(VERSION 3.25)
project(fmeanet_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(fmeanet REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE fmea::semantics)
