# The `fmeanet` front end on hostile input (issue 14), run by ctest:
#   cmake -DFMEANET=<binary> -DWORK=<scratch dir> -P cli_reliability_test.cmake
# Each check runs a command and asserts its exit code and a piece of its message.
file(REMOVE_RECURSE "${WORK}")
file(MAKE_DIRECTORY "${WORK}")

include(${CMAKE_CURRENT_LIST_DIR}/../cmake/cli_checks.cmake)

# --- CLI values: trailing garbage, NaN, negative counts -------------------------------------
run(1 out ${FMEANET} graph query paper-true --belief slippery_terrain=1abc)
expect_in("${out}" "p of 'slippery_terrain' is '1abc', expected a finite number")
run(1 out ${FMEANET} graph query paper-true --belief slippery_terrain=nan)
expect_in("${out}" "expected a finite number")
run(105 out ${FMEANET} simulate-events --truth paper-true --n -1 --out ${WORK}/x.jsonl)
expect_in("${out}" "--n: expected an integer in [0, 100000000], got '-1'")
run(105 out ${FMEANET} graph corrupt paper-true --kind severity --seed -1 --out ${WORK}/x.json)
expect_in("${out}" "--seed: expected an integer in [0, 18446744073709551615]")
run(105 out ${FMEANET} calibrate --prior paper-misspecified --events ${WORK}/x.jsonl
    --out ${WORK}/x.json --tau-conf inf)
expect_in("${out}" "--tau-conf: expected a finite number, got 'inf'")

# --- Inputs: devices, folders, duplicate keys, depth --------------------------------------
run(1 out ${FMEANET} graph validate /dev/zero)
expect_in("${out}" "/dev/zero: is a character device, expected a regular file")
run(1 out ${FMEANET} graph validate ${WORK})
expect_in("${out}" "is a directory, expected a regular file")
file(WRITE ${WORK}/dup.json "{\"name\": \"a\",\n \"name\": \"b\", \"causes\": [], \"modes\": [], \"effects\": [], \"links\": []}\n")
run(1 out ${FMEANET} graph validate ${WORK}/dup.json)
expect_in("${out}" "dup.json:2:7: duplicate key \"name\"")
string(REPEAT "[" 100000 open)
string(REPEAT "]" 100000 close)
file(WRITE ${WORK}/deep_config.json "{\"maps\": ${open}${close}}")
run(1 out ${FMEANET} render --config ${WORK}/deep_config.json --quiet)
expect_in("${out}" "deep_config.json:1:73: nested deeper than 64")
file(WRITE ${WORK}/deep_map.json "{\"width\": ${open}${close}}")
run(1 out ${FMEANET} render --map ${WORK}/deep_map.json --quiet)
expect_in("${out}" "nested deeper than 64")
file(WRITE ${WORK}/agents.json "{\"num_agents\": 4294967298}")
run(1 out ${FMEANET} render --config ${WORK}/agents.json --quiet)
expect_in("${out}" "agents.json: \"num_agents\" must be an integer in")

# --- Outputs: DOT injection, corrupt writes only valid graphs, no output over an input ------
file(WRITE ${WORK}/label.json [=[{"name": "x", "causes": [{"id": "c", "label": "a\"]; injected [shape=star"}],
 "modes": [{"id": "m"}], "effects": [{"id": "e", "severity": 1}],
 "links": [{"from": "c", "to": "m", "p": 1}, {"from": "m", "to": "e", "p": 1}]}]=])
run(0 out ${FMEANET} graph dot ${WORK}/label.json)
expect_in("${out}" [=[label="a\"]; injected [shape=star"]=])
expect_not_in("${out}" [=[label="a"]; injected]=])

file(WRITE ${WORK}/huge_severity.json [=[{"name": "x", "causes": [{"id": "c"}],
 "modes": [{"id": "m"}], "effects": [{"id": "e", "severity": 1e308}, {"id": "f", "severity": 1e308}],
 "links": [{"from": "c", "to": "m", "p": 1}, {"from": "m", "to": "e", "p": 0.5}, {"from": "m", "to": "f", "p": 0.5}]}]=])
run(1 out ${FMEANET} graph corrupt ${WORK}/huge_severity.json --kind severity --severity-factor 1e6
    --seed 3 --out ${WORK}/corrupted.json)
expect_in("${out}" "is not a finite number")
if(EXISTS ${WORK}/corrupted.json)
  message(FATAL_ERROR "graph corrupt wrote a graph that does not validate")
endif()
foreach(seed 1 2 3 4 5)
  run(0 out ${FMEANET} graph corrupt paper-true --kind severity --severity-factor 1e100 --seed ${seed}
      --out ${WORK}/c${seed}.json)
  run(0 out ${FMEANET} graph validate ${WORK}/c${seed}.json)
endforeach()
run(1 out ${FMEANET} graph corrupt ${WORK}/label.json --kind severity --out ${WORK}/label.json)
expect_in("${out}" "refusing to overwrite an input")

run(0 out ${FMEANET} simulate-events --truth paper-true --n 200 --seed 2 --out ${WORK}/log.jsonl)
file(READ ${WORK}/log.jsonl log_before)
run(1 out ${FMEANET} calibrate --prior paper-misspecified --events ${WORK}/log.jsonl
    --out ${WORK}/log.jsonl)
expect_in("${out}" "--out '${WORK}/log.jsonl' is the same file as --events")
run(1 out ${FMEANET} calibrate --prior paper-misspecified --events ${WORK}/log.jsonl
    --out ${WORK}/./log.jsonl)
expect_in("${out}" "refusing to overwrite an input")
file(READ ${WORK}/log.jsonl log_after)
if(NOT log_before STREQUAL log_after)
  message(FATAL_ERROR "calibrate changed its --events file")
endif()
run(1 out ${FMEANET} calibrate --prior paper-misspecified --events ${WORK}/log.jsonl
    --out ${WORK}/cal.json --report ${WORK}/cal.json)
expect_in("${out}" "--report '${WORK}/cal.json' is the same file as --out")
file(MAKE_DIRECTORY ${WORK}/folder)
run(1 out ${FMEANET} calibrate --prior paper-misspecified --events ${WORK}/log.jsonl
    --out ${WORK}/folder)
expect_in("${out}" "is a directory")
expect_not_in("${out}" "Success")

# A replaced file keeps its mode.
run(0 out ${FMEANET} calibrate --prior paper-misspecified --events ${WORK}/log.jsonl
    --out ${WORK}/cal.json)
file(CHMOD ${WORK}/cal.json PERMISSIONS OWNER_READ OWNER_WRITE)
run(0 out ${FMEANET} calibrate --prior paper-misspecified --events ${WORK}/log.jsonl
    --out ${WORK}/cal.json)
execute_process(COMMAND stat -c %a ${WORK}/cal.json OUTPUT_VARIABLE mode OUTPUT_STRIP_TRAILING_WHITESPACE)
if(NOT mode STREQUAL "600")
  message(FATAL_ERROR "the replaced file has mode ${mode}, expected 600")
endif()

# --- calibrate without usable events: an error, nothing written -----------------------------
file(WRITE ${WORK}/empty.jsonl "")
run(1 out ${FMEANET} calibrate --prior paper-misspecified --events ${WORK}/empty.jsonl
    --out ${WORK}/none.json --report ${WORK}/none_report.json)
expect_in("${out}" "no usable event in ${WORK}/empty.jsonl: 0 events read")
run(1 out ${FMEANET} calibrate --prior paper-misspecified --events ${WORK}/log.jsonl
    --out ${WORK}/none.json --tau-conf 1.0)
expect_in("${out}" "200 events read, 200 below --tau-conf 1")
if(EXISTS ${WORK}/none.json OR EXISTS ${WORK}/none_report.json)
  message(FATAL_ERROR "calibrate wrote output without a usable event")
endif()

# --- Scale: a sparse graph too large for dense tables is refused with the size --------------
set(causes "")
set(modes "")
set(effects "")
set(links "")
foreach(i RANGE 8999)
  string(APPEND causes "{\"id\":\"c${i}\"},")
  string(APPEND modes "{\"id\":\"m${i}\"},")
  string(APPEND effects "{\"id\":\"e${i}\",\"severity\":1},")
  string(APPEND links "{\"from\":\"c${i}\",\"to\":\"m${i}\",\"p\":1},{\"from\":\"m${i}\",\"to\":\"e${i}\",\"p\":1},")
endforeach()
string(REGEX REPLACE ",$" "" links "${links}")
file(WRITE ${WORK}/sparse.json "{\"name\":\"s\",\"causes\":[${causes}{\"id\":\"cx\"}],\"modes\":[${modes}{\"id\":\"mx\"}],\"effects\":[${effects}{\"id\":\"ex\",\"severity\":1}],\"links\":[${links},{\"from\":\"cx\",\"to\":\"mx\",\"p\":1},{\"from\":\"mx\",\"to\":\"ex\",\"p\":1}]}")
run(0 out ${FMEANET} graph validate ${WORK}/sparse.json)
expect_in("${out}" "ok (9001 causes, 9001 modes, 9001 effects, 18002 links)")
run(1 out ${FMEANET} graph corrupt ${WORK}/sparse.json --kind severity --out ${WORK}/sc.json)
expect_in("${out}" "GiB, more than the limit of 67108864 entries")

# --- render: integer options checked as text; images replaced whole, or not at all ----------
foreach(bad "--width;0x10" "--height;1e3" "--agents;3x" "--map-index;-1" "--steps;-2147483648"
            "--cell-size;28.5")
  list(GET bad 0 flag)
  list(GET bad 1 value)
  run(105 out ${FMEANET} render ${flag} ${value} --quiet)
  expect_in("${out}" "${flag}: expected an integer in [")
endforeach()
run(1 out ${FMEANET} render --width 0 --quiet)
expect_in("${out}" "width = 0, expected >= 1")
run(0 out ${FMEANET} render --width 8 --height 6 --agents 2 --quiet --out ${WORK}/map.png)
file(CHMOD ${WORK}/map.png PERMISSIONS OWNER_READ OWNER_WRITE)
file(READ ${WORK}/map.png png_before HEX)
# A write that fails mid-way (`ulimit -f 1`: 512 bytes in sh; SIGXFSZ ignored, so write() says EFBIG)
# names the reason and leaves the previous image whole. (No ";" in the command: run() takes a
# CMake list.)
run(1 out sh -c "trap '' XFSZ && ulimit -f 1 && exec '${FMEANET}' render --width 30 --height 30 --quiet --out '${WORK}/map.png'")
expect_in("${out}" "write failed (previous content kept): File too large")
file(READ ${WORK}/map.png png_after HEX)
if(NOT png_before STREQUAL png_after)
  message(FATAL_ERROR "a failed render changed the previous image")
endif()
file(GLOB leftovers ${WORK}/.map.png.tmp.*)
if(leftovers)
  message(FATAL_ERROR "a failed render left ${leftovers}")
endif()
run(0 out ${FMEANET} render --width 9 --height 6 --agents 2 --quiet --out ${WORK}/map.png)
execute_process(COMMAND stat -c %a ${WORK}/map.png OUTPUT_VARIABLE mode OUTPUT_STRIP_TRAILING_WHITESPACE)
if(NOT mode STREQUAL "600")
  message(FATAL_ERROR "the replaced image has mode ${mode}, expected 600")
endif()
run(1 out ${FMEANET} render --quiet --out ${WORK}/folder)
expect_in("${out}" "is a directory")
