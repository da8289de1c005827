# fmea::solvers — calibration of the FMEA tables from logged events (section III-A, eq. (5)).
# Ceres (default backend) and NLopt (second backend) are private dependencies: no Ceres or NLopt
# header appears in the public headers.
find_package(Ceres 2.1 REQUIRED)
find_package(NLopt REQUIRED PATHS /usr/lib/x86_64-linux-gnu/cmake/nlopt_cxx NO_DEFAULT_PATH)

fmea_library(solvers
  SOURCES
    src/calibration_options.cpp
    src/diagnostic_noise.cpp
    src/event_statistics.cpp
    src/problem.cpp
    src/minimizer.cpp
    src/objective.cpp
    src/ceres_minimizer.cpp
    src/nlopt_minimizer.cpp
    src/accuracy.cpp
    src/calibrator.cpp
    src/online_calibrator.cpp
    src/report.cpp
    src/intervals.cpp
  PUBLIC_DEPS fmea::semantics
  PRIVATE_DEPS Ceres::ceres NLopt::nlopt_cxx nlohmann_json::nlohmann_json)
target_include_directories(fmea_solvers PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
