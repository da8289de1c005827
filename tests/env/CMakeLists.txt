fmea_test(env_tests
  SOURCES
    config_test.cpp
    map_test.cpp
    metrics_test.cpp
    world_test.cpp
    vec_env_test.cpp
    vec_env_state_test.cpp
    scripted_test.cpp
    rooms_test.cpp
    headroom_test.cpp
    frontier_test.cpp
    render_test.cpp
    recording_test.cpp
    alloc_counter.cpp
  LIBS fmea::env GTest::gmock PkgConfig::CAIRO GIF::GIF)
