# Warnings for the project's own code; third-party headers come in as SYSTEM includes.
function(fmea_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic)
endfunction()

# fmea_library(<layer> SOURCES ... DEPENDS ...): one CMake target per top-level folder, named
# fmea_<layer>, exported as fmea::<layer> (in the export set EXPORT, default fmeanetTargets),
# public headers in <layer>/include/fmea/<layer>/.
function(fmea_library layer)
  cmake_parse_arguments(ARG "" "EXPORT" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  if(NOT ARG_EXPORT)
    set(ARG_EXPORT fmeanetTargets)
  endif()
  add_library(fmea_${layer} ${ARG_SOURCES})
  add_library(fmea::${layer} ALIAS fmea_${layer})
  set_target_properties(fmea_${layer} PROPERTIES EXPORT_NAME ${layer} OUTPUT_NAME fmea_${layer})
  target_include_directories(fmea_${layer} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(fmea_${layer} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  fmea_warnings(fmea_${layer})
  install(TARGETS fmea_${layer} EXPORT ${ARG_EXPORT}
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endfunction()

# fmea_test(<name> [WHOLE] SOURCES ... LIBS ...): a GoogleTest binary registered with ctest, one
# ctest entry per test case; WHOLE registers the binary as one entry (for LibTorch binaries, whose
# 0.7 s start-up would otherwise be paid once per test case).
function(fmea_test name)
  cmake_parse_arguments(ARG "WHOLE" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  fmea_warnings(${name})
  if(ARG_WHOLE)
    add_test(NAME ${name} COMMAND ${name})
    set_tests_properties(${name} PROPERTIES ENVIRONMENT "FMEA_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
      PROPERTIES ENVIRONMENT "FMEA_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
  endif()
endfunction()
