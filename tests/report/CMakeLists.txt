fmea_test(report_tests
  SOURCES html_report_test.cpp
  LIBS fmea::report GTest::gmock)
