# fmea::experiments — evaluation suites, the paper's tables and figures, the demo.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)

fmea_library(experiments
  SOURCES
    src/curves.cpp
    src/figures.cpp
    src/demo.cpp
    src/estimate.cpp
    src/job_pool.cpp
    src/reproduce.cpp
    src/reproduce_tables.cpp
    src/runs.cpp
    src/table_specs.cpp
  EXPORT fmeanetPolicyTargets
  PUBLIC_DEPS fmea::policy
  PRIVATE_DEPS fmea::solvers fmea::env $<BUILD_INTERFACE:PkgConfig::CAIRO> $<INSTALL_INTERFACE:cairo>)
target_precompile_headers(fmea_experiments PRIVATE <torch/torch.h>)
