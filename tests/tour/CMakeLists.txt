# Issue 32: the tours run as written. run_tour.py runs every sh and python block of README.md,
# docs/python.md and docs/worksheets.md in order, in a fresh folder, long commands with the small
# budgets it prints (and the documents state). With the LibTorch layers or the Python module
# built, a missing fmeanet-learn or module is a failure; without them the blocks that need them
# are skipped and the test reports SKIP (77). Heavy (trainings, reproduce, curves: 1.5-2.5
# minutes on 2 cores, 4.5 beside a build), so it runs alone (RUN_SERIAL).
if(FMEA_BUILD_POLICY)
  set(tour_learn required)
else()
  set(tour_learn absent)
endif()
if(FMEA_PYTHON)
  set(tour_module required)
  set(tour_python ${Python3_EXECUTABLE})
else()
  set(tour_module absent)   # the runner itself needs only the standard library
  find_program(tour_python NAMES python3 HINTS /usr/bin REQUIRED)
endif()
set(tour_args --source ${PROJECT_SOURCE_DIR} --build ${PROJECT_BINARY_DIR} --python ${tour_python})

add_test(NAME tour.docs
  COMMAND ${tour_python} ${CMAKE_CURRENT_SOURCE_DIR}/run_tour.py ${tour_args}
          --learn ${tour_learn} --python-module ${tour_module}
          README.md docs/python.md docs/worksheets.md)
set_tests_properties(tour.docs PROPERTIES
  TIMEOUT 900 RUN_SERIAL TRUE SKIP_RETURN_CODE 77 LABELS tour
  REQUIRED_FILES $<TARGET_FILE:fmeanet>)

# The runner itself: a wrong command in a document fails it, naming the document and the line.
add_test(NAME tour.runner_self_test
  COMMAND ${tour_python} ${CMAKE_CURRENT_SOURCE_DIR}/self_test.py ${tour_args})
set_tests_properties(tour.runner_self_test PROPERTIES
  TIMEOUT 120 LABELS tour REQUIRED_FILES $<TARGET_FILE:fmeanet>)
