// `fmeanet demo`: the main job of `make demo`.
#include "commands.hpp"

#include "fmea/semantics/distance.hpp"
#include "fmea/semantics/inference.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/presets.hpp"

#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

namespace fmea::cli {
namespace {

using namespace fmea::semantics;

struct DemoArgs {
  std::string out = "demo-out";
};

void run_demo(const DemoArgs& args) {
  std::filesystem::create_directories(args.out);
  const Tables truth = tables_from_graph(load_preset("paper-true"));
  const Tables prior = tables_from_graph(load_preset("paper-misspecified"));
  std::ostringstream report;
  report << "== FMEA semantics: the world's true tables (paper-true, Tables VII(b)/VIII(d))\n\n"
         << format_tables(truth) << "\n== The expert's mis-specified prior (paper-misspecified,"
         << " Tables VII(a)/VIII(c))\n\n"
         << format_tables(prior);

  const TableDistance d = distance(prior, truth);
  report << "\n== Where the prior is wrong (|prior - truth| > 0.01)\n";
  for (int c = 0; c < truth.num_causes(); ++c) {
    for (int m = 0; m < truth.num_modes(); ++m) {
      if (std::abs(prior.w_cm(c, m) - truth.w_cm(c, m)) > 0.01) {
        report << "  P(" << truth.schema.mode_ids[m] << " | " << truth.schema.cause_ids[c]
               << "): prior " << prior.w_cm(c, m) << ", truth " << truth.w_cm(c, m) << "\n";
      }
    }
  }
  for (int m = 0; m < truth.num_modes(); ++m) {
    for (int e = 0; e < truth.num_effects(); ++e) {
      if (std::abs(prior.w_me(m, e) - truth.w_me(m, e)) > 0.01) {
        report << "  P(" << truth.schema.effect_ids[e] << " | " << truth.schema.mode_ids[m]
               << "): prior " << prior.w_me(m, e) << ", truth " << truth.w_me(m, e) << "\n";
      }
    }
  }
  report << "  total KL(prior || truth) over rows = " << std::setprecision(4) << d.total_kl
         << ", largest entry error = " << d.max_abs << "\n";

  const Vector uniform = Vector::Constant(truth.num_causes(), 1.0 / truth.num_causes());
  const int damage = *truth.schema.effect_index("damage");
  report << "\n== Diagnosis: which cause explains an observed 'damage'? (uniform cause prior)\n";
  const Posterior pt = cause_given_effect(truth, uniform, damage);
  const Posterior pp = cause_given_effect(prior, uniform, damage);
  for (int c = 0; c < truth.num_causes(); ++c) {
    report << "  " << std::left << std::setw(26) << truth.schema.cause_ids[c] << std::right
           << " truth " << std::fixed << std::setprecision(3) << pt.posterior[c] << "   prior "
           << pp.posterior[c] << "\n";
  }
  report << "\n== FMEA worksheet under the truth (top 8 chains)\n"
         << format_ranking(truth, fmea_ranking(truth), 8);

  std::cout << report.str();
  write_file_atomic(args.out + "/semantics-report.txt", report.str());
  std::cout << "\nwrote " << args.out << "/semantics-report.txt\n";
}

}  // namespace

void register_demo_command(CLI::App& app) {
  auto args = std::make_shared<DemoArgs>();
  auto* demo = app.add_subcommand("demo", "Run the main demonstration and write its outputs");
  demo->add_option("--out", args->out, "output folder")->capture_default_str();
  demo->callback([args] { run_demo(*args); });
}

}  // namespace fmea::cli
