include(GoogleTest)
add_subdirectory(semantics)
add_subdirectory(solvers)
add_subdirectory(env)
