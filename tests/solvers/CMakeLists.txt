# solvers tests
fmea_test(solvers_tests
  SOURCES
    event_statistics_test.cpp
    objective_test.cpp
    calibrator_test.cpp
    online_calibrator_test.cpp
    report_test.cpp
    diagnostic_noise_test.cpp
  LIBS fmea::solvers)
