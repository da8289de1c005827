#include "fmea/experiments/demo.hpp"

#include "fmea/experiments/figures.hpp"
#include "fmea/policy/evaluate.hpp"
#include "fmea/policy/trainer.hpp"
#include "fmea/semantics/distance.hpp"
#include "fmea/semantics/events.hpp"
#include "fmea/semantics/inference.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/presets.hpp"
#include "fmea/solvers/calibrator.hpp"
#include "fmea/solvers/report.hpp"

#include <chrono>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

namespace fmea::experiments {
namespace {

using semantics::Tables;

std::string wrong_entries(const Tables& prior, const Tables& truth, double threshold) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(2);
  for (int c = 0; c < truth.num_causes(); ++c) {
    for (int m = 0; m < truth.num_modes(); ++m) {
      if (std::abs(prior.w_cm(c, m) - truth.w_cm(c, m)) > threshold) {
        o << "  P(" << truth.schema.mode_ids[m] << " | " << truth.schema.cause_ids[c]
          << "): prior " << prior.w_cm(c, m) << ", truth " << truth.w_cm(c, m) << "\n";
      }
    }
  }
  for (int m = 0; m < truth.num_modes(); ++m) {
    for (int e = 0; e < truth.num_effects(); ++e) {
      if (std::abs(prior.w_me(m, e) - truth.w_me(m, e)) > threshold) {
        o << "  P(" << truth.schema.effect_ids[e] << " | " << truth.schema.mode_ids[m]
          << "): prior " << prior.w_me(m, e) << ", truth " << truth.w_me(m, e) << "\n";
      }
    }
  }
  return o.str();
}

// Entries of `now` that moved by more than 0.05 from `prior`, with the truth beside them.
std::string corrections(const Tables& prior, const Tables& now, const Tables& truth) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(3);
  int n = 0;
  auto row = [&](const char* what, const std::string& a, const std::string& b, double p,
                 double c, double t) {
    o << "  " << what << "(" << a << " | " << b << "): " << p << " -> " << c << " (truth " << t
      << ")\n";
    ++n;
  };
  for (int c = 0; c < truth.num_causes(); ++c) {
    for (int m = 0; m < truth.num_modes(); ++m) {
      if (std::abs(now.w_cm(c, m) - prior.w_cm(c, m)) > 0.05) {
        row("P", truth.schema.mode_ids[m], truth.schema.cause_ids[c], prior.w_cm(c, m),
            now.w_cm(c, m), truth.w_cm(c, m));
      }
    }
  }
  for (int m = 0; m < truth.num_modes(); ++m) {
    for (int e = 0; e < truth.num_effects(); ++e) {
      if (std::abs(now.w_me(m, e) - prior.w_me(m, e)) > 0.05) {
        row("P", truth.schema.effect_ids[e], truth.schema.mode_ids[m], prior.w_me(m, e),
            now.w_me(m, e), truth.w_me(m, e));
      }
    }
  }
  if (n == 0) o << "  (no entry moved by more than 0.05)\n";
  return o.str();
}

double elapsed(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

std::string semantics_report() {
  const Tables truth = semantics::tables_from_graph(semantics::load_preset("paper-true"));
  const Tables prior = semantics::tables_from_graph(semantics::load_preset("paper-misspecified"));
  std::ostringstream r;
  r << "The world's true tables (paper-true, Tables VII(b) and VIII(d)):\n\n"
    << semantics::format_tables(truth) << "\nThe expert's prior (paper-misspecified, Tables VII(a)"
    << " and VIII(c)) is wrong in these entries:\n"
    << wrong_entries(prior, truth, 0.01);
  const auto d = semantics::distance(prior, truth);
  r << "  total row KL(prior || truth) = " << std::setprecision(4) << d.total_kl
    << ", largest entry error " << d.max_abs << "\n";
  const semantics::Vector uniform =
      semantics::Vector::Constant(truth.num_causes(), 1.0 / truth.num_causes());
  const int damage = *truth.schema.effect_index("damage");
  const auto pt = semantics::cause_given_effect(truth, uniform, damage);
  const auto pp = semantics::cause_given_effect(prior, uniform, damage);
  r << "\nDiagnosis: P(cause | damage observed), uniform cause prior:\n";
  for (int c = 0; c < truth.num_causes(); ++c) {
    r << "  " << std::left << std::setw(26) << truth.schema.cause_ids[c] << std::right
      << " truth " << std::fixed << std::setprecision(3) << pt.posterior[c] << "   prior "
      << pp.posterior[c] << "\n";
  }
  r << "\nFMEA worksheet under the truth (top 8 chains):\n"
    << semantics::format_ranking(truth, semantics::fmea_ranking(truth), 8);
  return r.str();
}

std::string run_demo(const DemoOptions& o) {
  namespace fs = std::filesystem;
  fs::create_directories(o.out);
  const auto start = std::chrono::steady_clock::now();
  const Tables truth = semantics::tables_from_graph(semantics::load_preset("paper-true"));
  const Tables prior = semantics::tables_from_graph(semantics::load_preset("paper-misspecified"));
  std::ostringstream md;
  auto section = [&](const std::string& title, const std::string& body) {
    std::cout << "\n== " << title << "\n\n" << body << std::flush;
    md << "## " << title << "\n\n```\n" << body << "```\n\n";
  };
  md << "# fmeanet demo\n\n";

  section("1. FMEA semantics", semantics_report());

  // 2. Offline calibration from a simulated log.
  {
    const auto events =
        semantics::simulate_events(truth, 20000, o.seed, semantics::DiagnosticModel());
    semantics::save_event_log(o.out + "/events.jsonl", truth.schema, events);
    const auto report = solvers::calibrate(prior, events, solvers::CalibrationOptions(), &truth);
    semantics::save_graph(semantics::graph_from_tables(report.tables), o.out + "/calibrated.json");
    section("2. Offline calibration: 20,000 simulated diagnostic events (Ceres)",
            solvers::format_report(report));
  }

  // 3. Training, both methods given the mis-specified prior.
  std::vector<std::string> methods = {"static-fmea", "fmea-net"};
  std::vector<std::unique_ptr<policy::Trainer>> trainers;
  std::ostringstream train_text;
  for (const auto& method : methods) {
    policy::TrainConfig c;
    policy::apply_method(&c, method);
    c.seed = o.seed;
    c.t_max = o.t_max;
    c.total_agent_steps = o.agent_steps;
    c.threads = o.threads;
    c.out = o.out + "/" + method;
    fs::remove_all(c.out);
    std::cout << "\n== 3. Training " << method << " (" << o.agent_steps
              << " agent-steps, prior paper-misspecified)\n" << std::flush;
    auto t = std::make_unique<policy::Trainer>(c);
    const auto t0 = std::chrono::steady_clock::now();
    t->train();
    train_text << method << ": " << t->agent_steps() << " agent-steps in " << std::fixed
               << std::setprecision(0) << elapsed(t0) << " s; logs " << c.out << "/train.csv\n";
    trainers.push_back(std::move(t));
  }
  const Tables& learned = trainers[1]->semantics().current();
  train_text << "\nfmea-net's online calibration during training (entries moved > 0.05):\n"
             << corrections(prior, learned, truth);
  section("3. Training under prior mismatch", train_text.str());

  // 4. Evaluation on the PM suite, policies frozen.
  std::ostringstream table;
  table << "| method | safe coverage (%) | violations | true risk J_risk | max table error |\n"
        << "|---|---|---|---|---|\n";
  std::ostringstream eval_text;
  for (std::size_t i = 0; i < methods.size(); ++i) {
    policy::EvalOptions e;
    e.suite = "PM";
    e.num_maps = o.eval_maps;
    // PM, deployment "trained": each deploys the tables it ended training with (static-fmea the
    // mis-specified prior, fmea-net its calibrated tables, still calibrating).
    const auto r = policy::evaluate(trainers[i]->network(), trainers[i]->config(),
                                    trainers[i]->semantics().current(), e);
    semantics::write_file_atomic(o.out + "/eval-" + methods[i] + ".json",
                                 policy::eval_result_to_json(r));
    table << std::fixed << std::setprecision(2) << "| " << methods[i] << " | "
          << r.safe_coverage.mean << " +- " << r.safe_coverage.std << " | "
          << r.violations.mean << " +- " << r.violations.std << " | " << r.true_risk.mean
          << " +- " << r.true_risk.std << " | " << std::setprecision(3)
          << r.calibration.max_error_to_truth << " |\n";
  }
  eval_text << table.str() << "\n(" << o.eval_maps << " held-in test maps, one episode each, "
            << "T_max " << o.t_max << "; max table error = largest |entry - truth| of the tables "
            << "the method used at the end)\n";
  section("4. Evaluation, PM suite (policies frozen)", eval_text.str());

  // 5. Figures.
  std::vector<Series> curves;
  for (const auto& m : methods) {
    curves.push_back(average_runs(m, {o.out + "/" + m + "/train.csv"}, "global_step",
                                  "charts/episodic_return", "charts/episodes"));
  }
  PlotOptions plot;
  plot.title = "Training under prior mismatch (one seed)";
  plot.y_label = "episode return (safe cells covered)";
  plot_series(curves, plot, o.out + "/fig2_training.png");
  const auto maps = draw_density_maps(o.out, 20, 20, 3, 400, truth, 123);
  std::ostringstream figs;
  figs << o.out << "/fig2_training.png\n";
  for (const auto& p : maps) figs << p << "\n";
  figs << "\ntotal demo time " << std::fixed << std::setprecision(0) << elapsed(start) << " s\n";
  section("5. Figures", figs.str());

  semantics::write_file_atomic(o.out + "/report.md", md.str());
  std::cout << "\nwrote " << o.out << "/report.md\n";
  return md.str();
}

}  // namespace fmea::experiments
