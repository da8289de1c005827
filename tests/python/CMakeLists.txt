# The pytest suites of the Python module, one ctest entry. rollout_stream is the C++ side of the
# determinism test; the fmeanet binary is the CLI the calibration and error tests compare with.
add_executable(rollout_stream rollout_stream.cpp)
target_link_libraries(rollout_stream PRIVATE fmea::env)
fmea_warnings(rollout_stream)

add_test(NAME python.pytest
  COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(python.pytest PROPERTIES
  TIMEOUT 600
  ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;FMEANET=$<TARGET_FILE:fmeanet>;ROLLOUT_STREAM=$<TARGET_FILE:rollout_stream>;FMEA_SOURCE_DIR=${PROJECT_SOURCE_DIR};FMEA_BINARY_DIR=${PROJECT_BINARY_DIR};PYTHONDONTWRITEBYTECODE=1")
