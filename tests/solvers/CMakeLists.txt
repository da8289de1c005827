# solvers tests
fmea_test(solvers_tests
  SOURCES
    event_statistics_test.cpp
    objective_test.cpp
    calibrator_test.cpp
  LIBS fmea::solvers)
