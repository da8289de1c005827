# fmea::env — the hazardous coverage world (section II). Cairo draws the maps; it stays private.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET GLOBAL cairo)  # GLOBAL: render_test reads PNGs

fmea_library(env
  SOURCES
    src/config.cpp
    src/config_json.cpp
    src/map.cpp
    src/map_io.cpp
    src/metrics.cpp
    src/world_core.cpp
    src/world.cpp
    src/vec_env.cpp
    src/state_io.cpp
    src/scripted.cpp
    src/headroom.cpp
    src/frontier.cpp
    src/render.cpp
  PUBLIC_DEPS fmea::semantics
  # An installed static fmea_env needs libcairo at link time; PkgConfig::CAIRO only exists in
  # this build tree.
  PRIVATE_DEPS $<BUILD_INTERFACE:PkgConfig::CAIRO> $<INSTALL_INTERFACE:cairo>)
target_include_directories(fmea_env PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
