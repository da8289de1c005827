fmea_test(semantics_tests
  SOURCES
    corruption_test.cpp
    csv_test.cpp
    distance_test.cpp
    events_test.cpp
    folder_lock_test.cpp
    graph_test.cpp
    inference_test.cpp
    json_io_test.cpp
    presets_test.cpp
    printable_test.cpp
    suggest_test.cpp
    progress_test.cpp
    strict_json_test.cpp
    tables_test.cpp
    worksheet_test.cpp
  LIBS fmea::semantics GTest::gmock)
