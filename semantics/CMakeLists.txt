# Presets are shipped as JSON files and compiled in, so `load_preset("paper-true")` works from any
# working directory and in installed programs.
file(GLOB FMEA_PRESET_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/presets/*.json)
set(FMEA_PRESET_ENTRIES "")
foreach(preset_file IN LISTS FMEA_PRESET_FILES)
  get_filename_component(preset_name ${preset_file} NAME_WE)
  file(READ ${preset_file} preset_text)
  string(APPEND FMEA_PRESET_ENTRIES "    {\"${preset_name}\", R\"fmeapreset(${preset_text})fmeapreset\"},\n")
endforeach()
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/scales/default.json FMEA_DEFAULT_SCALES)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
             ${CMAKE_CURRENT_SOURCE_DIR}/scales/default.json)
configure_file(src/preset_data.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/preset_data.cpp @ONLY)

fmea_library(semantics
  SOURCES
    src/graph.cpp
    src/tables.cpp
    src/json_io.cpp
    src/presets.cpp
    src/inference.cpp
    src/corruption.cpp
    src/distance.cpp
    src/events.cpp
    src/strict_json.cpp
    src/folder_lock.cpp
    src/csv.cpp
    src/printable.cpp
    src/suggest.cpp
    src/progress.cpp
    src/worksheet.cpp
    ${CMAKE_CURRENT_BINARY_DIR}/preset_data.cpp
  PUBLIC_DEPS Eigen3::Eigen Boost::headers nlohmann_json::nlohmann_json
  PRIVATE_DEPS Boost::graph csv)
target_include_directories(fmea_semantics PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
install(DIRECTORY presets/ DESTINATION ${CMAKE_INSTALL_DATADIR}/fmeanet/presets)
install(DIRECTORY scales/ DESTINATION ${CMAKE_INSTALL_DATADIR}/fmeanet/scales)
