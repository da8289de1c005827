# solvers tests
fmea_test(solvers_tests
  SOURCES
    event_statistics_test.cpp
    objective_test.cpp
    calibrator_test.cpp
    online_calibrator_test.cpp
    report_test.cpp
    diagnostic_noise_test.cpp
    intervals_test.cpp
    accuracy_test.cpp
  LIBS fmea::solvers)

if(TARGET fmeanet)
  add_test(NAME solvers.cli_calibrate
    COMMAND ${CMAKE_COMMAND} -DFMEANET=$<TARGET_FILE:fmeanet>
            -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_calibrate_work
            -P ${CMAKE_CURRENT_SOURCE_DIR}/cli_calibrate_test.cmake)
endif()
