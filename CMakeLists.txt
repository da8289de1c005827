cmake_minimum_required(VERSION 3.25)
project(fmeanet VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(FMEA_BUILD_TESTS "Build the unit tests" ON)
option(FMEA_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(FMEA_BUILD_POLICY "Build the LibTorch layers (policy, experiments, fmeanet-learn)" ON)
option(FMEA_BUILD_PYTHON "Build the Python module (python/) when Python 3 and pybind11 are found" ON)
# `make fuzz`: clang-15 with libFuzzer, ASan and UBSan over the readers (tests/fuzz).
option(FMEA_FUZZ "Build the libFuzzer harnesses instead of their corpus replays" OFF)
if(FMEA_FUZZ)
  add_compile_options(-fsanitize=address,undefined,fuzzer-no-link -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# `make sanitize`: AddressSanitizer + UndefinedBehaviorSanitizer over everything built (used with
# Debug and FMEA_BUILD_POLICY=OFF: LibTorch is not built with ASan). Any report fails the test.
option(FMEA_SANITIZE "Build with -fsanitize=address,undefined" OFF)
if(FMEA_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

include(GNUInstallDirs)
include(cmake/FmeaHelpers.cmake)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Boost 1.74 REQUIRED COMPONENTS graph)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(CLI11 REQUIRED)

add_subdirectory(semantics)
add_subdirectory(solvers)
add_subdirectory(env)
add_subdirectory(report)
if(FMEA_BUILD_POLICY)
  # Imported targets are directory-scoped: find LibTorch here so that policy, tests and cli see it.
  find_package(Torch REQUIRED)
  add_subdirectory(policy)
  add_subdirectory(experiments)
endif()
add_subdirectory(cli)
add_subdirectory(examples)

# `import fmeanet` (python/): only when Python 3 with its headers, NumPy and pybind11 are there.
# The interpreter defaults to Debian's /usr/bin/python3, the one python3-numpy and python3-pytest
# (scripts/install-deps.sh) are installed for; a pyenv or venv python3 earlier on PATH usually
# lacks them. -DPython3_EXECUTABLE=... chooses another.
set(FMEA_PYTHON OFF)
if(FMEA_BUILD_PYTHON AND NOT FMEA_FUZZ)
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 3.9 COMPONENTS Interpreter Development.Module NumPy)
  # pybind11 as headers only: the module is built by Python3_add_library with the interpreter
  # found above, not by pybind11's own (older) Python search.
  set(PYBIND11_NOPYTHON ON)
  find_package(pybind11 2.10 CONFIG QUIET)
  if(Python3_FOUND AND Python3_NumPy_FOUND AND pybind11_FOUND)
    set(FMEA_PYTHON ON)
    add_subdirectory(python)
  else()
    message(STATUS "fmeanet: Python module not built (needs python3-dev, python3-numpy and "
                   "pybind11-dev: scripts/install-deps.sh)")
  endif()
endif()

if(FMEA_FUZZ AND NOT FMEA_BUILD_TESTS)
  add_subdirectory(tests/fuzz)
endif()
if(FMEA_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(FMEA_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

# Installation: libraries, public headers, presets and a package config, so that another CMake
# project can `find_package(fmeanet)` and link `fmea::semantics`.
include(CMakePackageConfigHelpers)
install(EXPORT fmeanetTargets NAMESPACE fmea:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/fmeanet)
configure_package_config_file(cmake/fmeanetConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/fmeanetConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/fmeanet)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/fmeanetConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/fmeanetConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/fmeanetConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/fmeanet)
