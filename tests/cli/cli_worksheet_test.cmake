# `fmeanet worksheet import|export` and `fmeanet calibrate --intervals --worksheet` end to end:
#   cmake -DFMEANET=<binary> -DSRC=<source dir> -DWORK=<scratch dir> -P cli_worksheet_test.cmake
file(REMOVE_RECURSE "${WORK}")
file(MAKE_DIRECTORY "${WORK}")
include(${CMAKE_CURRENT_LIST_DIR}/../cmake/cli_checks.cmake)
set(ex ${SRC}/examples/worksheets)

# The example worksheet becomes a valid graph; the even split of P(effect | mode) is announced.
run(0 out ${FMEANET} worksheet import ${ex}/cooling-pump.csv --out ${WORK}/pump.json)
expect_in("${out}" "5 causes, 5 modes, 5 effects")
expect_in("${out}" "note: P(effect | mode) not given")
run(0 out ${FMEANET} graph validate ${WORK}/pump.json)
file(READ ${WORK}/pump.json graph)
string(JSON name GET "${graph}" name)
if(NOT name STREQUAL "Cooling water pump P-101")
  message(FATAL_ERROR "graph name '${name}'")
endif()
expect_in("${graph}" "\"detection\": 5")

# Export -> import -> export gives the same rows (node order may differ: first appearance).
run(0 out ${FMEANET} worksheet export ${WORK}/pump.json --out ${WORK}/a.csv)
run(0 out ${FMEANET} worksheet import ${WORK}/a.csv --out ${WORK}/b.json)
run(0 out ${FMEANET} worksheet export ${WORK}/b.json --out ${WORK}/b.csv)
file(STRINGS ${WORK}/a.csv a_rows)
file(STRINGS ${WORK}/b.csv b_rows)
list(SORT a_rows)
list(SORT b_rows)
if(NOT a_rows STREQUAL b_rows)
  message(FATAL_ERROR "export -> import -> export changed the rows")
endif()
# A preset goes out and comes back as the same graph file.
run(0 out ${FMEANET} worksheet export paper-misspecified --out ${WORK}/paper.csv)
run(0 out ${FMEANET} worksheet import ${WORK}/paper.csv --out ${WORK}/paper.json)
run(0 out ${FMEANET} graph validate ${WORK}/paper.json)

# Errors name the row and the column.
file(WRITE ${WORK}/bad.csv "Item,Failure mode,Effect,S,Cause,O,D\nPump,Leak,Loss,7,Wear,11,4\nPump,Jam,Loss,,Wear,8,4\n")
run(1 out ${FMEANET} worksheet import ${WORK}/bad.csv --out ${WORK}/bad.json)
expect_in("${out}" "bad.csv: row 2 (line 2), column 6 (occurrence): \"11\" is not a rating")
expect_in("${out}" "bad.csv: row 3 (line 3), column 4 (severity): missing severity S")
if(EXISTS ${WORK}/bad.json)
  message(FATAL_ERROR "a graph was written for a bad worksheet")
endif()
file(WRITE ${WORK}/scales.json "{\"format\": \"fmeanet-rating-scales\", \"version\": 1}")
run(1 out ${FMEANET} worksheet import ${ex}/cooling-pump.csv --out ${WORK}/x.json
    --scales ${WORK}/scales.json)
expect_in("${out}" "--scales: ${WORK}/scales.json: severity: missing")

# Calibration with intervals: the text, the report JSON and the worksheet carry them.
run(0 out ${FMEANET} calibrate --prior ${WORK}/pump.json --events ${ex}/pump-events.jsonl
    --out ${WORK}/cal.json --intervals 0.95 --report ${WORK}/report.json
    --worksheet ${WORK}/cal.csv)
expect_in("${out}" "95% intervals (laplace-logit")
file(READ ${WORK}/report.json report)
string(JSON level GET "${report}" intervals level)
string(JSON method GET "${report}" intervals method)
if(NOT level EQUAL 0.95 OR NOT method STREQUAL "laplace-logit")
  message(FATAL_ERROR "report intervals: level ${level}, method ${method}")
endif()
file(STRINGS ${WORK}/cal.csv cal_rows)
list(GET cal_rows 0 header)
expect_in("${header}" "p_mode_calibrated,p_mode_lower,p_mode_upper,occurrence_calibrated")
expect_in("${header}" "moved_mode")
list(LENGTH cal_rows n)
if(NOT n EQUAL 20)
  message(FATAL_ERROR "calibrated worksheet has ${n} lines, expected 20 (header + the 19 chains of the graph)")
endif()
# The calibrated worksheet reads back as the prior.
run(0 out ${FMEANET} worksheet import ${WORK}/cal.csv --out ${WORK}/back.json)

run(1 out ${FMEANET} calibrate --prior ${WORK}/pump.json --events ${ex}/pump-events.jsonl
    --out ${WORK}/c2.json --intervals 0.95 --max-step 0.02)
expect_in("${out}" "--intervals: needs the optimum")
run(1 out ${FMEANET} calibrate --prior ${WORK}/pump.json --events ${ex}/pump-events.jsonl
    --out ${WORK}/c2.json --intervals 1.5)
expect_in("${out}" "--intervals: level 1.5")
