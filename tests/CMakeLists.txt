include(GoogleTest)
add_subdirectory(semantics)
add_subdirectory(solvers)
add_subdirectory(env)

# Installs into a temporary prefix and builds a find_package(fmeanet) consumer against it.
add_test(NAME install.find_package_consumer
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install/install_test.sh ${PROJECT_BINARY_DIR}
          ${PROJECT_SOURCE_DIR})
set_tests_properties(install.find_package_consumer PROPERTIES TIMEOUT 300)

if(FMEA_BUILD_POLICY)
  add_subdirectory(policy)
  add_subdirectory(experiments)
endif()

# The command line end to end (graph commands, errors, train -> resume -> eval through the
# fmeanet -> fmeanet-learn hand-off).
add_test(NAME cli.end_to_end COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_test.sh ${PROJECT_BINARY_DIR})
set_tests_properties(cli.end_to_end PROPERTIES TIMEOUT 600)

# `fmeanet eval --policy`: the reference policies through the front end, without a checkpoint.
if(FMEA_BUILD_POLICY)
  add_test(NAME cli.eval_reference
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/eval_reference_test.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(cli.eval_reference PROPERTIES TIMEOUT 300)
endif()
