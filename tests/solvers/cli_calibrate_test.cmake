# `fmeanet simulate-events` and `fmeanet calibrate` end to end, run by ctest:
#   cmake -DFMEANET=<binary> -DWORK=<scratch dir> -P cli_calibrate_test.cmake
file(REMOVE_RECURSE "${WORK}")
file(MAKE_DIRECTORY "${WORK}")

include(${CMAKE_CURRENT_LIST_DIR}/../cmake/cli_checks.cmake)

# A synthetic log from the paper's true tables.
run(0 out ${FMEANET} simulate-events --truth paper-true --n 20000 --seed 1 --out ${WORK}/log.jsonl)
expect_in("${out}" "wrote 20000 events from paper-true")
file(STRINGS ${WORK}/log.jsonl lines)
list(LENGTH lines n)
if(NOT n EQUAL 20000)
  message(FATAL_ERROR "the log has ${n} lines, expected 20000")
endif()

# Calibrating the mis-specified prior corrects its 12 wrong links.
run(0 out ${FMEANET} calibrate --prior paper-misspecified --events ${WORK}/log.jsonl
    --out ${WORK}/calibrated.json --reference paper-true --report ${WORK}/report.json)
expect_in("${out}" "corrected links (12):")
expect_in("${out}" "P(slip | slippery_terrain)")
expect_in("${out}" "0.200 -> 0.7")
file(READ ${WORK}/report.json report)
string(JSON converged GET "${report}" solver converged)
string(JSON moved LENGTH "${report}" moved)
string(JSON lines_read GET "${report}" log lines_read)
if(NOT converged STREQUAL "ON" OR NOT moved EQUAL 12 OR NOT lines_read EQUAL 20000)
  message(FATAL_ERROR "report: converged ${converged}, moved ${moved}, lines ${lines_read}")
endif()
run(0 out ${FMEANET} graph validate ${WORK}/calibrated.json)

# Bad lines: an error naming the line, or skipped and counted with --skip-bad.
list(GET lines 0 good)
file(WRITE ${WORK}/bad.jsonl "${good}\n{\"cause\":\"low_battery\",\"mode\":\"nap\"}\n${good}\n{\"cause\":\"low_battery\",\"confidence\":7}\n")
run(1 out ${FMEANET} calibrate --prior paper-misspecified --events ${WORK}/bad.jsonl
    --out ${WORK}/c.json)
expect_in("${out}" "bad.jsonl:2: unknown mode \"nap\"")
run(0 out ${FMEANET} calibrate --prior paper-misspecified --events ${WORK}/bad.jsonl
    --out ${WORK}/c.json --skip-bad)
expect_in("${out}" "skipped 2 bad lines: 1 bad confidence, 1 unknown id")
expect_in("${out}" "bad.jsonl:4: confidence 7 is outside [0, 1]")

# Options are checked with the flag named.
run(1 out ${FMEANET} calibrate --prior paper-misspecified --events ${WORK}/log.jsonl
    --out ${WORK}/c.json --max-step -1)
expect_in("${out}" "--max-step: max_step = -1")
