# One binary, four ctest entries: the unit tests; the tiny-preset reproduction end to end (every
# table, the calibration check) and the curves, which run fmeanet-learn jobs; the demo at a tiny
# budget.
add_executable(experiments_tests reproduce_test.cpp curves_test.cpp demo_test.cpp)
target_link_libraries(experiments_tests PRIVATE fmea::experiments fmea::policy fmea::semantics
                      GTest::gtest GTest::gtest_main)
target_include_directories(experiments_tests PRIVATE ${PROJECT_SOURCE_DIR}/experiments/src)
target_precompile_headers(experiments_tests PRIVATE <torch/torch.h>)
fmea_warnings(experiments_tests)
add_test(NAME experiments_tests COMMAND experiments_tests --gtest_filter=-ReproduceTiny.*:CurvesTiny.*:DemoTiny.*)
add_test(NAME experiments.reproduce_tiny COMMAND experiments_tests --gtest_filter=ReproduceTiny.*)
add_test(NAME experiments.curves_tiny COMMAND experiments_tests --gtest_filter=CurvesTiny.*)
add_test(NAME experiments.demo_tiny COMMAND experiments_tests --gtest_filter=DemoTiny.*)
set_tests_properties(experiments_tests experiments.reproduce_tiny experiments.curves_tiny
                     experiments.demo_tiny PROPERTIES
  ENVIRONMENT "FMEA_SOURCE_DIR=${PROJECT_SOURCE_DIR};FMEANET_LEARN=$<TARGET_FILE:fmeanet-learn>")
set_tests_properties(experiments.reproduce_tiny experiments.curves_tiny experiments.demo_tiny
                     PROPERTIES TIMEOUT 900)
