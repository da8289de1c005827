# `fmeanet`: the front end. It links only the layers without LibTorch, so graph, calibrate,
# simulate-events and render start fast; train/eval/reproduce/demo are handed to `fmeanet-learn`.
add_executable(fmeanet
  src/main.cpp
  src/graph_command.cpp
  src/calibrate_command.cpp
  src/learn_handoff.cpp
  src/render_command.cpp
  src/headroom_command.cpp
  src/report_command.cpp
  src/values.cpp
  src/worksheet_command.cpp)
target_link_libraries(fmeanet PRIVATE fmea::semantics fmea::solvers fmea::env fmea::report
                                      CLI11::CLI11)
target_include_directories(fmeanet PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
fmea_warnings(fmeanet)
install(TARGETS fmeanet RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

if(FMEA_BUILD_POLICY)
  add_executable(fmeanet-learn src/learn_main.cpp src/frontier_command.cpp src/record_command.cpp
                             src/values.cpp)
  target_link_libraries(fmeanet-learn PRIVATE fmea::experiments fmea::policy CLI11::CLI11)
  target_include_directories(fmeanet-learn PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_precompile_headers(fmeanet-learn PRIVATE <torch/torch.h>)
  fmea_warnings(fmeanet-learn)
  install(TARGETS fmeanet-learn RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
