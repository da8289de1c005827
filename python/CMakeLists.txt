# The Python module `fmeanet`: a compiled extension `fmeanet._fmeanet` (pybind11) over
# fmea::semantics, fmea::solvers and fmea::env, and the pure-Python package around it (the
# PettingZoo-style wrapper and the spaces). Built into ${CMAKE_BINARY_DIR}/python/fmeanet, so
# `PYTHONPATH=build/python python3 -c "import fmeanet"` works from the build tree.
set(FMEA_PYTHON_PACKAGE_DIR ${CMAKE_CURRENT_BINARY_DIR}/fmeanet)

Python3_add_library(fmeanet_python MODULE WITH_SOABI
  src/module.cpp
  src/semantics_bindings.cpp
  src/solvers_bindings.cpp
  src/env_bindings.cpp
  src/validate.cpp)
target_link_libraries(fmeanet_python PRIVATE pybind11::headers Python3::NumPy
  fmea::semantics fmea::solvers fmea::env)
set_target_properties(fmeanet_python PROPERTIES
  OUTPUT_NAME _fmeanet
  LIBRARY_OUTPUT_DIRECTORY ${FMEA_PYTHON_PACKAGE_DIR}
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)
fmea_warnings(fmeanet_python)
# The static fmea libraries are linked into a shared module, where every call between their
# default-visibility functions would go through the PLT (they could be interposed); bind them
# inside the module, as in an executable.
target_link_options(fmeanet_python PRIVATE -Wl,-Bsymbolic)

# fmeanet._policy: trained policies (LibTorch), a module of its own so that `import fmeanet`
# never loads LibTorch; built with the policy layer.
if(TARGET fmea::policy)
  Python3_add_library(fmeanet_policy_python MODULE WITH_SOABI src/policy_module.cpp
    src/validate.cpp)
  target_link_libraries(fmeanet_policy_python PRIVATE pybind11::headers fmea::policy)
  set_target_properties(fmeanet_policy_python PROPERTIES
    OUTPUT_NAME _policy
    LIBRARY_OUTPUT_DIRECTORY ${FMEA_PYTHON_PACKAGE_DIR}
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON)
  fmea_warnings(fmeanet_policy_python)
  target_link_options(fmeanet_policy_python PRIVATE -Wl,-Bsymbolic)
  add_dependencies(fmeanet_policy_python fmeanet_python)
endif()

# The pure-Python files, copied next to the extension at build time.
set(FMEA_PYTHON_FILES __init__.py _checks.py _repr.py env.py policy.py spaces.py vector.py)
set(copied "")
foreach(f IN LISTS FMEA_PYTHON_FILES)
  add_custom_command(OUTPUT ${FMEA_PYTHON_PACKAGE_DIR}/${f}
    COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/fmeanet/${f}
            ${FMEA_PYTHON_PACKAGE_DIR}/${f}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fmeanet/${f})
  list(APPEND copied ${FMEA_PYTHON_PACKAGE_DIR}/${f})
endforeach()
add_custom_target(fmeanet_python_files ALL DEPENDS ${copied})
add_dependencies(fmeanet_python fmeanet_python_files)

# Installed as a site package of the prefix (Debian's python3 has
# /usr/local/lib/python3.X/dist-packages on its path).
set(FMEA_PYTHON_INSTALL_DIR
  lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages
  CACHE STRING "Where `cmake --install` puts the fmeanet package, relative to the prefix")
install(TARGETS fmeanet_python LIBRARY DESTINATION ${FMEA_PYTHON_INSTALL_DIR}/fmeanet)
if(TARGET fmeanet_policy_python)
  install(TARGETS fmeanet_policy_python LIBRARY DESTINATION ${FMEA_PYTHON_INSTALL_DIR}/fmeanet)
endif()
foreach(f IN LISTS FMEA_PYTHON_FILES)
  install(FILES fmeanet/${f} DESTINATION ${FMEA_PYTHON_INSTALL_DIR}/fmeanet)
endforeach()
