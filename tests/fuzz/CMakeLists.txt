# libFuzzer harnesses, one per reader. With FMEA_FUZZ (clang-15, `make fuzz`) each is a fuzzer
# built with ASan + UBSan; otherwise each is a replay program that ctest runs over its corpus
# (seeds and every input that ever crashed), so regressions are caught by `make test`.
#
# The train config and checkpoint state readers live in the policy layer but use no LibTorch:
# their sources are compiled into the harness, so that fuzzing needs no LibTorch build.
find_package(ZLIB REQUIRED)
set(policy_src ${PROJECT_SOURCE_DIR}/policy/src)
set(graph_json_libs fmea::semantics)
set(event_line_libs fmea::semantics)
set(worksheet_csv_libs fmea::semantics)
set(env_config_libs fmea::env)
set(map_set_libs fmea::env)
set(train_config_sources ${policy_src}/config.cpp)
set(train_config_libs fmea::env)
set(checkpoint_state_sources ${policy_src}/checkpoint_state.cpp)
set(checkpoint_state_libs fmea::semantics ZLIB::ZLIB)
foreach(harness graph_json event_line worksheet_csv env_config map_set train_config checkpoint_state)
  if(FMEA_FUZZ)
    set(target fuzz_${harness})
    add_executable(${target} ${harness}_fuzzer.cpp ${${harness}_sources})
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  else()
    set(target fuzz_replay_${harness})
    add_executable(${target} ${harness}_fuzzer.cpp replay_main.cpp ${${harness}_sources})
    fmea_warnings(${target})
    add_test(NAME fuzz.replay.${harness}
      COMMAND ${target} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${harness})
  endif()
  target_link_libraries(${target} PRIVATE ${${harness}_libs})
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/policy/include ${policy_src})
endforeach()
