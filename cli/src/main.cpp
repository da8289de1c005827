#include "commands.hpp"
#include "values.hpp"

#include <exception>
#include <iostream>

int main(int argc, char** argv) {
  if (const int rc = fmea::cli::hand_off_learn_command(argc, argv); rc >= 0) return rc;
  CLI::App app{"fmeanet: differentiable, calibratable FMEA for safe multi-agent coverage"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "fmeanet 0.1.0");
  fmea::cli::register_graph_commands(app);
  fmea::cli::register_calibrate_commands(app);
  fmea::cli::register_render_command(app);
  fmea::cli::register_headroom_command(app);
  fmea::cli::register_worksheet_commands(app);
  fmea::cli::register_report_command(app);
  fmea::cli::register_learn_commands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return fmea::cli::exit_on_parse_error(app, e);
  } catch (const std::exception& e) {
    return fmea::cli::exit_on_error(e);
  }
  return 0;
}
