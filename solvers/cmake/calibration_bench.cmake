# bench/calibration_bench: included from bench/CMakeLists.txt, so paths are relative to bench/.
add_executable(calibration_bench ${CMAKE_CURRENT_SOURCE_DIR}/calibration_bench.cpp)
target_link_libraries(calibration_bench PRIVATE fmea::solvers benchmark::benchmark)
fmea_warnings(calibration_bench)
