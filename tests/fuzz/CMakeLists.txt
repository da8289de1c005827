# libFuzzer harnesses, one per reader. With FMEA_FUZZ (clang-15, `make fuzz`) each is a fuzzer
# built with ASan + UBSan; otherwise each is a replay program that ctest runs over its corpus
# (seeds and every input that ever crashed), so regressions are caught by `make test`.
foreach(harness graph_json event_line worksheet_csv)
  if(FMEA_FUZZ)
    add_executable(fuzz_${harness} ${harness}_fuzzer.cpp)
    target_link_libraries(fuzz_${harness} PRIVATE fmea::semantics)
    target_link_options(fuzz_${harness} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(fuzz_replay_${harness} ${harness}_fuzzer.cpp replay_main.cpp)
    target_link_libraries(fuzz_replay_${harness} PRIVATE fmea::semantics)
    fmea_warnings(fuzz_replay_${harness})
    add_test(NAME fuzz.replay.${harness}
      COMMAND fuzz_replay_${harness} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${harness})
  endif()
endforeach()
