# Included by the command-line tests that ctest runs as `cmake -P` scripts:
#   run(EXPECTED_RC OUT_VAR command...)   runs the command (at most 60 s), fails the test unless it
#                                         exits with EXPECTED_RC, and puts stdout + stderr in OUT_VAR
#   expect_in(TEXT PATTERN)               fails the test unless PATTERN occurs in TEXT
#   expect_not_in(TEXT PATTERN)           fails the test if PATTERN occurs in TEXT
function(run expected_rc out_var)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err
                  TIMEOUT 60)
  if(NOT rc EQUAL expected_rc)
    message(FATAL_ERROR "exit code ${rc}, expected ${expected_rc}: ${ARGN}\n${out}\n${err}")
  endif()
  set(${out_var} "${out}${err}" PARENT_SCOPE)
endfunction()

function(expect_in text pattern)
  string(FIND "${text}" "${pattern}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "expected to find '${pattern}' in:\n${text}")
  endif()
endfunction()

function(expect_not_in text pattern)
  string(FIND "${text}" "${pattern}" at)
  if(NOT at EQUAL -1)
    message(FATAL_ERROR "did not expect '${pattern}' in:\n${text}")
  endif()
endfunction()
