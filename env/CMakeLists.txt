# fmea::env — the hazardous coverage world (section II). Cairo draws the maps; it stays private.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET GLOBAL cairo)  # GLOBAL: render_test reads PNGs
find_package(GIF 5 REQUIRED GLOBAL)  # giflib: animated GIFs (recording.cpp); GLOBAL: its test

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
    src/recording.cpp
  PUBLIC_DEPS fmea::semantics
  # An installed static fmea_env needs libcairo and libgif at link time; PkgConfig::CAIRO and
  # GIF::GIF only exist in this build tree.
  PRIVATE_DEPS $<BUILD_INTERFACE:PkgConfig::CAIRO> $<INSTALL_INTERFACE:cairo>
               $<BUILD_INTERFACE:GIF::GIF> $<INSTALL_INTERFACE:gif>)
target_include_directories(fmea_env PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
