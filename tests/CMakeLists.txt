include(GoogleTest)
add_subdirectory(semantics)
