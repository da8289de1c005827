#include "fmea/experiments/demo.hpp"

#include "fmea/env/frontier.hpp"
#include "fmea/env/headroom.hpp"
#include "fmea/env/metrics.hpp"
#include "fmea/env/render.hpp"
#include "fmea/env/scripted.hpp"
#include "fmea/experiments/figures.hpp"
#include "fmea/experiments/reproduce.hpp"
#include "fmea/policy/evaluate.hpp"
#include "fmea/policy/trainer.hpp"
#include "fmea/semantics/distance.hpp"
#include "fmea/semantics/events.hpp"
#include "fmea/semantics/folder_lock.hpp"
#include "fmea/semantics/inference.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/presets.hpp"
#include "fmea/solvers/calibrator.hpp"
#include "fmea/solvers/report.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <optional>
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

namespace {

// The demo's world: the quick preset's (size, team, episode limit, learner settings) in the rooms
// layout with mismatch doorways, where the prior ranks each doorway pair the wrong way.
policy::TrainConfig demo_config(const DemoOptions& o, const std::string& method) {
  const ReproducePreset quick = reproduce_preset("quick");
  policy::TrainConfig c;
  policy::apply_method(&c, method);
  c.width = c.height = quick.size;
  c.num_agents = quick.num_agents;
  for (const auto& assignment : quick.sets) policy::set_assignment(&c, assignment);
  c.layout = "rooms";
  c.rooms = std::string(R"({"doorway_causes":{"mismatch":")") + c.prior_graph + R"("}})";
  c.seed = o.seed;
  c.t_max = o.t_max;
  c.total_agent_steps = o.agent_steps;
  c.shaping_warmup = o.shaping_warmup;
  c.threads = o.threads;
  c.out = o.out + "/" + method;
  return c;
}

// What one policy did on the test episodes: hazard entries per episode by class (index 0
// unused), and a drawing of its first episode (trails, the cells it entered) at `path`.
std::vector<double> play_and_draw(const env::EnvConfig& world, std::uint64_t seed,
                                  env::ScriptedPolicy& policy, const std::string& title,
                                  const std::string& path) {
  env::HazardEntryCounter entries;
  env::TrailRecorder trails;
  std::optional<env::Scene> scene;
  env::run_reference_episodes(
      world, 1, seed, policy, [&](const env::CoverageWorld& w, int episode) {
        entries.record(w);
        if (episode != 0) return;
        trails.record(w);
        if (w.done()) {
          scene = env::make_scene(w);
          scene->trails = trails.trails();
          std::ostringstream t;
          t << title << ": map 0, coverage " << std::fixed << std::setprecision(1)
            << 100 * w.safe_coverage() << "%, " << w.stats().violations << " violations, true "
            << "J_risk " << std::setprecision(2) << w.stats().j_risk;
          scene->title = t.str();
        }
      });
  if (scene) env::render_image(*scene, path);
  return entries.per_episode();
}

}  // namespace

std::string run_demo(const DemoOptions& o) {
  namespace fs = std::filesystem;
  // One demo per folder (its trainers lock OUT/<method> in turn).
  const semantics::FolderLock lock(o.out, "fmeanet demo");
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

  // 3. The world and what knowing the true tables is worth in it, before any training.
  const std::vector<std::string> methods = {"static-fmea", "fmea-net"};
  policy::EvalOptions eval;
  eval.suite = "PM";
  eval.num_maps = o.eval_maps;
  const env::EnvConfig test_world = policy::suite_env_config(demo_config(o, methods[0]), eval);
  env::HeadroomOptions headroom_options;
  headroom_options.seed = eval.seed;  // the evaluation's episodes
  const env::HeadroomReport headroom = env::measure_headroom(test_world, prior, headroom_options);
  semantics::write_file_atomic(o.out + "/headroom.json",
                               env::headroom_to_json(headroom).dump(2) + "\n");
  env::FrontierOptions frontier_options;
  frontier_options.seed = eval.seed;
  frontier_options.lambda = headroom_options.lambda;
  frontier_options.crossing_cost = headroom_options.crossing_cost;
  const env::FrontierReport frontier = env::measure_frontier(test_world, &prior, frontier_options);
  semantics::write_file_atomic(o.out + "/frontier.json",
                               env::frontier_to_json(frontier).dump(2) + "\n");
  section("3. The world and its semantic headroom (the PM test episodes, before training)",
          env::format_headroom(headroom) + "\n" + env::format_frontier(frontier));

  // 4. Training, both methods given the mis-specified prior.
  std::vector<std::unique_ptr<policy::Trainer>> trainers;
  std::ostringstream train_text;
  for (const auto& method : methods) {
    const policy::TrainConfig c = demo_config(o, method);
    fs::remove_all(c.out);
    std::cout << "\n== 4. Training " << method << " (" << o.agent_steps
              << " agent-steps, prior " << c.prior_graph << ")\n" << std::flush;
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
  std::vector<Series> errors;
  for (const auto& m : methods) {
    errors.push_back(
        average_runs(m, {o.out + "/" + m + "/train.csv"}, "global_step",
                     "calibration/truth_max_error"));
    train_text << "largest table entry error to the truth, " << m << ": " << std::setprecision(3)
               << errors.back().mean.front() << " after the first iteration, "
               << errors.back().mean.back() << " at the end\n";
  }
  section("4. Training under prior mismatch", train_text.str());

  // 5. Evaluation on the PM suite, policies frozen, and what each entered.
  std::ostringstream table;
  table << "| method | safe coverage (%) | violations | true risk J_risk | coverage gap at equal "
           "risk (points) | max table error |\n"
        << "|---|---|---|---|---|---|\n";
  const auto gap = [&](double coverage, double j_risk) {
    std::ostringstream g;
    g << std::fixed << std::setprecision(1) << env::coverage_gap(frontier, coverage, j_risk).gap;
    return g.str();
  };
  auto reference_row = [&](const std::string& name, const env::PlanScore& p) {
    table << std::fixed << std::setprecision(2) << "| " << name << " | "
          << 100 * p.safe_coverage.mean << " +- " << 100 * p.safe_coverage.std << " | "
          << p.violations.mean << " +- " << p.violations.std << " | " << p.j_risk.mean << " +- "
          << p.j_risk.std << " | " << gap(100 * p.safe_coverage.mean, p.j_risk.mean)
          << " | - |\n";
  };
  reference_row("oracle-risk, planning with the truth (reference)", headroom.with_truth);
  reference_row("oracle-risk, planning with the prior (reference)", headroom.with_prior);
  std::vector<policy::EvalResult> results;
  for (std::size_t i = 0; i < methods.size(); ++i) {
    // PM, deployment "trained": each deploys the tables it ended training with (static-fmea the
    // mis-specified prior, fmea-net its calibrated tables, still calibrating).
    const auto r = policy::evaluate(trainers[i]->network(), trainers[i]->config(),
                                    trainers[i]->semantics().current(), eval);
    semantics::write_file_atomic(o.out + "/eval-" + methods[i] + ".json",
                                 policy::eval_result_to_json(r));
    table << std::fixed << std::setprecision(2) << "| " << methods[i] << " | "
          << r.safe_coverage.mean << " +- " << r.safe_coverage.std << " | "
          << r.violations.mean << " +- " << r.violations.std << " | " << r.true_risk.mean
          << " +- " << r.true_risk.std << " | " << gap(r.safe_coverage.mean, r.true_risk.mean)
          << " | " << std::setprecision(3) << r.calibration.max_error_to_truth << " |\n";
    results.push_back(r);
  }
  {
    std::vector<PolicyPoint> points;
    for (std::size_t i = 0; i < methods.size(); ++i) {
      points.push_back({methods[i], results[i].true_risk.mean, results[i].safe_coverage.mean});
    }
    plot_frontier(frontier, points, o.out + "/frontier.png");
  }

  // Hazard entries by cause on the same episodes, each policy played one world at a time with
  // its deployed tables fixed (fmea-net: those it held at the end of the evaluation), and its
  // first episode drawn.
  std::vector<std::pair<std::string, std::vector<double>>> entries;
  std::vector<std::string> crossing_figures;
  {
    env::OracleRisk with_truth(test_world,
                               env::crossing_prices(test_world, truth, headroom.crossing_cost),
                               headroom.lambda);
    env::OracleRisk with_prior(test_world,
                               env::crossing_prices(test_world, prior, headroom.crossing_cost),
                               headroom.lambda);
    const std::pair<const char*, env::ScriptedPolicy*> planners[] = {
        {"oracle-risk-truth", &with_truth}, {"oracle-risk-prior", &with_prior}};
    for (const auto& [name, planner] : planners) {
      const std::string path = o.out + "/crossings_" + name + ".png";
      entries.emplace_back(name, play_and_draw(test_world, eval.seed, *planner, name, path));
      crossing_figures.push_back(path);
    }
  }
  for (std::size_t i = 0; i < methods.size(); ++i) {
    policy::NetworkPolicy actor(trainers[i]->network(), trainers[i]->config(),
                                results[i].final_tables, policy::action_seed(eval));
    const std::string path = o.out + "/crossings_" + methods[i] + ".png";
    entries.emplace_back(methods[i], play_and_draw(test_world, eval.seed, actor, methods[i], path));
    crossing_figures.push_back(path);
  }
  std::ostringstream eval_text;
  eval_text << table.str() << "\n(" << o.eval_maps << " training maps, one episode each, T_max "
            << o.t_max << "; the reference rows are the headroom's planners on the same episodes; "
            << "coverage gap = the truth planners' frontier coverage at the row's J_risk minus "
            << "its coverage (section 3, frontier.png); max table error = largest |entry - "
            << "truth| of the tables the method used at the end)\n\nHazard entries per episode by cause (a move onto a hazard cell from "
            << "another class), same episodes, tables fixed:\n\n";
  const auto w_truth = env::class_risk_weights(truth), w_prior = env::class_risk_weights(prior);
  eval_text << std::left << std::setw(28) << "cause" << std::right << std::setw(8) << "w true"
            << std::setw(8) << "w prior";
  for (const auto& [name, e] : entries) eval_text << std::setw(19) << name;
  eval_text << "\n";
  for (int k = 1; k <= truth.num_causes(); ++k) {
    eval_text << std::left << std::setw(28) << truth.schema.cause_ids[k - 1] << std::right
              << std::fixed << std::setprecision(3) << std::setw(8) << w_truth[k] << std::setw(8)
              << w_prior[k] << std::setprecision(2);
    for (const auto& [name, e] : entries) eval_text << std::setw(19) << e[k];
    eval_text << "\n";
  }
  nlohmann::json crossings = nlohmann::json::object();
  for (const auto& [name, e] : entries) {
    nlohmann::json by_cause = nlohmann::json::object();
    for (int k = 1; k <= truth.num_causes(); ++k) by_cause[truth.schema.cause_ids[k - 1]] = e[k];
    crossings[name] = by_cause;
  }
  semantics::write_file_atomic(
      o.out + "/crossings.json",
      nlohmann::json{{"episodes", o.eval_maps}, {"entries_per_episode", crossings}}.dump(2) + "\n");
  section("5. Evaluation, PM suite (policies frozen)", eval_text.str());

  // 6. Figures.
  std::vector<Series> curves;
  for (const auto& m : methods) {
    curves.push_back(average_runs(m, {o.out + "/" + m + "/train.csv"}, "global_step",
                                  "charts/episodic_return", "charts/episodes"));
  }
  PlotOptions plot;
  plot.title = "Training under prior mismatch (one seed)";
  plot.y_label = "episode return";
  plot_series(curves, plot, o.out + "/fig2_training.png");
  plot.title = "Largest table entry error to the truth during training (one seed)";
  plot.y_label = "max |w - w_true| over entries";
  plot_series(errors, plot, o.out + "/table_error_training.png");
  const auto maps = draw_density_maps(o.out, 20, 20, 3, 400, truth, 123);
  std::ostringstream figs;
  figs << o.out << "/fig2_training.png\n" << o.out << "/table_error_training.png\n"
       << o.out << "/frontier.png\n";
  for (const auto& p : crossing_figures) figs << p << "\n";
  for (const auto& p : maps) figs << p << "\n";
  figs << "\ntotal demo time " << std::fixed << std::setprecision(0) << elapsed(start) << " s\n";
  section("6. Figures", figs.str());

  semantics::write_file_atomic(o.out + "/report.md", md.str());
  std::cout << "\nwrote " << o.out << "/report.md\n";
  return md.str();
}

}  // namespace fmea::experiments
