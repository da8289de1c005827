include(GoogleTest)
add_subdirectory(semantics)
add_subdirectory(solvers)
add_subdirectory(report)
add_subdirectory(env)
add_subdirectory(fuzz)
if(FMEA_PYTHON)
  add_subdirectory(python)
endif()

# Installs into a temporary prefix and builds a find_package(fmeanet) consumer against it (not
# in a sanitizer build: the consumer is built without the sanitizer runtime its libraries need).
if(NOT FMEA_SANITIZE)
  add_test(NAME install.find_package_consumer
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install/install_test.sh ${PROJECT_BINARY_DIR}
            ${PROJECT_SOURCE_DIR})
  set_tests_properties(install.find_package_consumer PROPERTIES TIMEOUT 300)
endif()

if(FMEA_BUILD_POLICY)
  add_subdirectory(policy)
  add_subdirectory(experiments)
endif()

# The command line end to end (graph commands, errors, train -> resume -> eval through the
# fmeanet -> fmeanet-learn hand-off). With the LibTorch layers built, a missing fmeanet-learn is a
# failure, not a reason to skip the training checks.
if(FMEA_BUILD_POLICY)
  set(cli_learn required)
else()
  set(cli_learn absent)
endif()
add_test(NAME cli.end_to_end
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_test.sh ${PROJECT_BINARY_DIR} ${cli_learn})
set_tests_properties(cli.end_to_end PROPERTIES TIMEOUT 600)

# The front end on hostile input: values, devices, duplicate keys, depth, outputs (issue 14).
add_test(NAME cli.reliability
  COMMAND ${CMAKE_COMMAND} -DFMEANET=$<TARGET_FILE:fmeanet>
          -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_reliability_work
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_reliability_test.cmake)
set_tests_properties(cli.reliability PROPERTIES TIMEOUT 300)

# `fmeanet headroom` and the rooms layout through the front end (no LibTorch needed).
add_test(NAME cli.headroom
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/headroom_test.sh ${PROJECT_BINARY_DIR})
set_tests_properties(cli.headroom PROPERTIES TIMEOUT 300)
# Training SIGKILLed at 20 random moments and resumed ends bit-identical; a checkpoint write that
# fails (file-size limit) keeps the previous one (issue 14, part 7).
if(FMEA_BUILD_POLICY)
  add_test(NAME cli.fault_injection
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/fault_injection_test.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(cli.fault_injection PROPERTIES TIMEOUT 400)
endif()

# One run per folder (issue 30): a second train, resume or reproduce into a folder in use is
# refused naming the first; a run killed with SIGKILL resumes (no stale lock).
if(FMEA_BUILD_POLICY)
  add_test(NAME cli.concurrent_runs
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/concurrent_runs_test.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(cli.concurrent_runs PROPERTIES TIMEOUT 600)
endif()

# Issue 30: no command writes over its inputs; control bytes in messages are escaped.
add_test(NAME cli.outputs_over_inputs
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/outputs_over_inputs_test.sh ${PROJECT_BINARY_DIR})
set_tests_properties(cli.outputs_over_inputs PROPERTIES TIMEOUT 300)

# `fmeanet eval --policy`: the reference policies through the front end, without a checkpoint.
if(FMEA_BUILD_POLICY)
  add_test(NAME cli.eval_reference
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/eval_reference_test.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(cli.eval_reference PROPERTIES TIMEOUT 300)
endif()

# `fmeanet report` on a graph too large to draw: refused before dot starts, no temporary file.
add_test(NAME cli.report_limits
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/report_limits_test.sh ${PROJECT_BINARY_DIR})
set_tests_properties(cli.report_limits PROPERTIES TIMEOUT 120)

# `fmeanet report` in headless Chromium (skipped, exit 77, only when chromium is absent).
add_test(NAME cli.report_browser
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/report_browser_test.sh ${PROJECT_BINARY_DIR}
          ${PROJECT_SOURCE_DIR})
set_tests_properties(cli.report_browser PROPERTIES TIMEOUT 180 SKIP_RETURN_CODE 77)

# An episode's HTML animation (`fmeanet render --animation`) in headless Chromium: #t=N shows
# frame N (skipped, exit 77, only when chromium is absent).
add_test(NAME cli.animation_browser
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/animation_browser_test.sh ${PROJECT_BINARY_DIR}
          ${PROJECT_SOURCE_DIR})
set_tests_properties(cli.animation_browser PROPERTIES TIMEOUT 180 SKIP_RETURN_CODE 77)

# `fmeanet worksheet import|export` and `calibrate --intervals --worksheet` end to end.
add_test(NAME cli.worksheet
  COMMAND ${CMAKE_COMMAND} -DFMEANET=$<TARGET_FILE:fmeanet> -DSRC=${PROJECT_SOURCE_DIR}
          -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_worksheet_work
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_worksheet_test.cmake)
set_tests_properties(cli.worksheet PROPERTIES TIMEOUT 300)

# Every command block of README.md, docs/python.md and docs/worksheets.md runs (issue 32).
add_subdirectory(tour)
