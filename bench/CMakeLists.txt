add_executable(semantics_bench semantics_bench.cpp)
target_link_libraries(semantics_bench PRIVATE fmea::semantics benchmark::benchmark)
fmea_warnings(semantics_bench)
