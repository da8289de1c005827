# fmea::report: the HTML report of a calibration (`fmeanet report`). Below policy: no LibTorch.
fmea_library(report
  SOURCES
    src/html_report.cpp
    src/dot_svg.cpp
  PUBLIC_DEPS fmea::semantics fmea::solvers)
