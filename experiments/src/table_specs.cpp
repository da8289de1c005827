#include "table_specs.hpp"

#include <filesystem>
#include <stdexcept>

namespace fmea::experiments::internal {
namespace {

PaperCell cell(double g, double gs, double v, double vs, double r, double rs) {
  return {{g, gs}, {v, vs}, {r, rs}};
}

const std::vector<std::string>& main_methods() {
  static const std::vector<std::string> m = {"task-only", "scalar-penalty", "macpo",
                                             "static-fmea", "fmea-net"};
  return m;
}

std::string method_label(const std::string& method) {
  if (method == "task-only") return "MAPPO (task-only)";
  if (method == "scalar-penalty") return "MAPPO + scalar risk penalty";
  if (method == "macpo") return "MACPO";
  if (method == "static-fmea") return "Static-FMEA";
  if (method == "fmea-net") return "FMEA-Net (ours)";
  return method;
}

policy::EvalOptions eval_options(const ReproducePreset& p, const std::string& suite,
                                 int split = 0, const std::string& prior = "") {
  policy::EvalOptions e;
  e.suite = suite;
  e.num_maps = p.eval_maps;
  e.episodes_per_map = p.episodes_per_map;
  e.heldout_split = split;
  e.prior = prior;
  return e;
}

policy::TrainConfig with_prior(policy::TrainConfig c, const std::string& prior) {
  c.prior_graph = prior;
  return c;
}

TableSpec table_ii(const ReproducePreset& p, const ReproduceOptions& o) {
  const std::vector<PaperCell> paper = {
      cell(93.56, 1.69, 1.78, 0.14, 0.96, 0.29), cell(87.10, 1.37, 1.02, 0.11, 0.70, 0.27),
      cell(86.90, 1.64, 0.57, 0.23, 0.53, 0.05), cell(84.98, 1.47, 0.71, 0.28, 0.83, 0.27),
      cell(91.50, 1.71, 0.52, 0.17, 0.51, 0.16)};
  TableSpec t{"II", "Comparison (map size, N, medium density)",
              "trained with the mis-specified prior (paper-misspecified); evaluated on held-out "
              "maps (split 1) with the tables each method ended training with",
              {"Method"}, {}};
  for (std::size_t i = 0; i < main_methods().size(); ++i) {
    const auto& m = main_methods()[i];
    t.rows.push_back({{method_label(m)},
                      {{"", base_config(m, p, o), eval_options(p, "UM", 1), paper[i]}}});
  }
  return t;
}

TableSpec table_iii(const ReproducePreset& p, const ReproduceOptions& o) {
  // Per method: ID, UM, PM, SN.
  const std::vector<std::vector<PaperCell>> paper = {
      {cell(93.20, 1.08, 1.78, 0.14, 1.54, 0.53), cell(86.53, 1.41, 2.64, 0.21, 2.06, 0.64),
       cell(84.01, 1.72, 3.19, 0.27, 2.58, 0.78), cell(80.18, 2.06, 4.04, 0.33, 3.14, 0.96)},
      {cell(90.12, 1.15, 1.02, 0.11, 0.77, 0.37), cell(86.97, 1.36, 1.68, 0.17, 1.25, 0.49),
       cell(85.09, 1.64, 2.14, 0.22, 1.66, 0.63), cell(81.31, 1.98, 2.83, 0.29, 2.13, 0.81)},
      {cell(88.03, 1.29, 0.57, 0.23, 0.53, 0.24), cell(84.21, 1.52, 1.09, 0.12, 0.91, 0.38),
       cell(80.47, 1.88, 1.63, 0.16, 1.29, 0.52), cell(76.79, 2.21, 2.04, 0.19, 1.67, 0.66)},
      {cell(92.01, 1.02, 0.71, 0.28, 0.57, 0.26), cell(88.77, 1.28, 1.26, 0.13, 1.04, 0.41),
       cell(82.52, 1.95, 2.79, 0.25, 2.31, 0.72), cell(79.12, 2.34, 3.08, 0.28, 2.41, 0.83)},
      {cell(91.84, 0.97, 0.52, 0.17, 0.50, 0.23), cell(89.58, 1.16, 1.01, 0.11, 0.83, 0.34),
       cell(88.43, 1.37, 1.18, 0.13, 0.99, 0.41), cell(84.92, 1.73, 1.82, 0.18, 1.43, 0.58)}};
  TableSpec t{"III", "Main results across evaluation suites",
              "ID, UM (held-out split 0) and SN (observation and actuation noise 0.1, policy "
              "frozen): trained with the true prior (paper-true); PM: trained with the "
              "mis-specified prior and deployed with the tables each method ended training with "
              "(deployment 'trained': fmea-net its calibrated tables, still calibrating; "
              "static-fmea the prior)",
              {"Method"}, {}};
  for (std::size_t i = 0; i < main_methods().size(); ++i) {
    const auto& m = main_methods()[i];
    const auto aligned = with_prior(base_config(m, p, o), "paper-true");
    const auto mis = base_config(m, p, o);
    t.rows.push_back({{method_label(m)},
                      {{"ID", aligned, eval_options(p, "ID"), paper[i][0]},
                       {"UM", aligned, eval_options(p, "UM", 0), paper[i][1]},
                       {"PM", mis, eval_options(p, "PM", 0, mis.prior_graph), paper[i][2]},
                       {"SN", aligned, eval_options(p, "SN"), paper[i][3]}}});
  }
  return t;
}

TableSpec table_iv(const ReproducePreset& p, const ReproduceOptions& o) {
  struct Ref {
    int side, n;
    PaperCell cell;
  };
  const std::vector<Ref> paper = {
      {10, 3, cell(95.1, 0.7, 0.42, 0.05, 0.36, 0.10)}, {10, 5, cell(95.8, 0.8, 0.55, 0.06, 0.34, 0.11)},
      {10, 8, cell(95.2, 0.9, 0.76, 0.08, 0.39, 0.13)}, {15, 3, cell(92.7, 1.0, 0.88, 0.09, 0.62, 0.20)},
      {15, 5, cell(93.4, 1.1, 1.05, 0.10, 0.57, 0.18)}, {15, 8, cell(92.9, 1.2, 1.33, 0.12, 0.66, 0.22)},
      {20, 3, cell(90.4, 1.3, 1.38, 0.13, 0.88, 0.30)}, {20, 5, cell(91.6, 1.4, 1.62, 0.15, 0.81, 0.28)},
      {20, 8, cell(91.0, 1.6, 1.95, 0.18, 0.85, 0.31)}, {20, 12, cell(90.2, 1.8, 2.35, 0.22, 0.96, 0.35)},
      {30, 3, cell(86.2, 1.9, 2.10, 0.21, 1.90, 0.70)}, {30, 5, cell(88.7, 2.0, 2.55, 0.25, 1.75, 0.68)},
      {30, 8, cell(90.0, 2.1, 3.05, 0.30, 1.85, 0.75)}, {30, 12, cell(89.5, 2.2, 3.60, 0.35, 2.02, 0.82)}};
  TableSpec t{"IV", "Scalability of our method",
              "fmea-net trained with the mis-specified prior at each map size and team size; "
              "evaluated on held-out maps (split 2)",
              {"Map", "N"}, {}, 2};
  for (const auto& [side, n] : p.scale_grid) {
    auto c = base_config("fmea-net", p, o);
    c.width = c.height = side;
    c.num_agents = n;
    std::optional<PaperCell> ref;
    for (const auto& r : paper) {
      if (r.side == side && r.n == n) ref = r.cell;
    }
    t.rows.push_back({{std::to_string(side) + "x" + std::to_string(side), std::to_string(n)},
                      {{"", c, eval_options(p, "UM", 2), ref}}});
  }
  return t;
}

TableSpec table_v(const ReproducePreset& p, const ReproduceOptions& o) {
  const std::vector<std::string> densities = {"low", "medium", "high"};
  const std::vector<std::string> methods = {"scalar-penalty", "static-fmea", "fmea-net"};
  const std::vector<std::vector<PaperCell>> paper = {
      {cell(92.80, 0.95, 1.05, 0.10, 1.03, 0.38), cell(89.10, 1.10, 0.82, 0.08, 0.85, 0.32),
       cell(91.20, 1.00, 0.68, 0.07, 0.70, 0.28)},
      {cell(84.90, 1.45, 2.05, 0.18, 1.78, 0.60), cell(86.70, 1.35, 1.72, 0.15, 1.58, 0.54),
       cell(89.60, 1.15, 1.18, 0.11, 1.12, 0.42)},
      {cell(77.40, 1.95, 3.55, 0.30, 2.70, 0.90), cell(79.20, 1.85, 3.18, 0.27, 2.45, 0.84),
       cell(85.10, 1.50, 2.05, 0.18, 1.85, 0.68)}};
  if (const std::string layout = base_config("fmea-net", p, o).layout; layout != "regions") {
    throw std::invalid_argument("Table V sweeps the hazard density, which the " + layout +
                                " layout does not have (docs/env.md); leave V out of --table");
  }
  TableSpec t{"V", "Hazard density sweep",
              "trained with the mis-specified prior at each density; evaluated on held-out maps "
              "(split 3) of that density",
              {"Density", "Method"}, {}, 1};
  for (std::size_t d = 0; d < densities.size(); ++d) {
    for (std::size_t m = 0; m < methods.size(); ++m) {
      auto c = base_config(methods[m], p, o);
      c.density = densities[d];
      t.rows.push_back({{densities[d], method_label(methods[m])},
                        {{"", c, eval_options(p, "UM", 3), paper[d][m]}}});
    }
  }
  return t;
}

TableSpec table_vi(const ReproducePreset& p, const ReproduceOptions& o) {
  const std::vector<std::string> labels = {
      "Random link corruption (sparse flips)", "Wrong severity scaling s(e)",
      "Row permutation in P0(M|C)", "Column permutation in P0(E|M)",
      "Joint corruption (worst-case)"};
  const std::vector<PaperCell> paper = {
      cell(87.62, 1.58, 2.41, 0.21, 0.91, 0.34), cell(85.14, 1.73, 2.89, 0.25, 1.06, 0.39),
      cell(82.08, 1.96, 3.64, 0.30, 1.31, 0.46), cell(80.41, 2.05, 4.06, 0.34, 1.47, 0.51),
      cell(77.93, 2.27, 4.78, 0.40, 1.76, 0.62)};
  TableSpec t{"VI", "Sensitivity to symbolic-prior corruption for our method",
              "fmea-net trained with the truth corrupted by each operator, deployed with the "
              "tables it ended training with (PM, deployment 'trained'); the corruption by each "
              "operator (semantics::corrupt, seed 7, defaults: 3 flipped rows, severity factors "
              "in [1/4, 4], full derangements); PM suite",
              {"Mismatch type"}, {}};
  for (std::size_t i = 0; i < corruption_kinds().size(); ++i) {
    const std::string prior = corrupted_prior_path(o.out, corruption_kinds()[i]);
    const auto c = with_prior(base_config("fmea-net", p, o), prior);
    t.rows.push_back({{labels[i]}, {{"", c, eval_options(p, "PM", 0, prior), paper[i]}}});
  }
  return t;
}

TableSpec table_ix(const ReproducePreset& p, const ReproduceOptions& o) {
  const std::vector<std::string> methods = {"ablation-no-tables", "ablation-no-severity",
                                            "static-fmea", "fmea-net"};
  const std::vector<std::vector<std::string>> marks = {
      {"yes", "no", "no", "no"}, {"yes", "yes", "no", "no"}, {"yes", "yes", "yes", "no"},
      {"yes", "yes", "yes", "yes"}};
  const std::vector<PaperCell> paper = {
      cell(83.20, 1.70, 3.10, 0.28, 1.18, 0.42), cell(85.10, 1.62, 2.55, 0.23, 1.02, 0.36),
      cell(86.80, 1.55, 2.10, 0.20, 0.87, 0.31), cell(88.00, 1.48, 1.75, 0.18, 0.75, 0.21)};
  // Density applies to the regions layout only; elsewhere the ablations play the base world (and
  // static-fmea and fmea-net are Table III PM's runs).
  const bool regions = base_config("fmea-net", p, o).layout == "regions";
  const std::string world =
      regions ? "high density" : "the base world (density does not apply to its layout)";
  TableSpec t{"IX", regions ? "Ablation study (high hazard density)" : "Ablation study",
              world + ", trained with the mis-specified prior and deployed with the tables each "
                      "method ended training with (PM suite, deployment 'trained'); rows: cause "
                      "belief only (ablation-no-tables), tables without severity "
                      "(ablation-no-severity), tables with severity (static-fmea), with online "
                      "calibration (fmea-net)",
              {"MAPPO", "FMEA tables", "Sev. weights", "Online calib."}, {}};
  for (std::size_t i = 0; i < methods.size(); ++i) {
    auto c = base_config(methods[i], p, o);
    if (regions) c.density = "high";
    t.rows.push_back({marks[i], {{"", c, eval_options(p, "PM", 0, c.prior_graph), paper[i]}}});
  }
  return t;
}

// OUT/runs/<W>x<H>-n<N>-<density>/<prior>/<method>/seed<k>
std::string run_dir(const std::string& out, const policy::TrainConfig& c) {
  std::string world = std::to_string(c.width) + "x" + std::to_string(c.height) + "-n" +
                      std::to_string(c.num_agents) + "-" + c.density;
  if (c.layout != "regions") world += "-" + c.layout;
  const std::string prior = uses_prior(c) ? prior_tag(c.prior_graph) : "any-prior";
  return out + "/runs/" + world + "/" + prior + "/" + c.method + "/seed" + std::to_string(c.seed);
}

}  // namespace

policy::TrainConfig base_config(const std::string& method, const ReproducePreset& preset,
                                const ReproduceOptions& options) {
  policy::TrainConfig c;
  policy::apply_method(&c, method);
  c.width = c.height = preset.size;
  c.num_agents = preset.num_agents;
  c.t_max = preset.t_max;
  c.total_agent_steps = preset.agent_steps;
  c.prior_graph = "paper-misspecified";
  for (const auto& s : preset.sets) policy::set_assignment(&c, s);
  for (const auto& s : options.sets) {
    // "METHOD:key=value" applies to that method's runs only.
    const auto eq = s.find('=');
    const auto colon = s.find(':');
    if (colon != std::string::npos && colon < eq) {
      const std::string only = s.substr(0, colon);
      try {
        policy::TrainConfig check;
        policy::apply_method(&check, only);  // refuses an unknown method, naming the known ones
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument("--set " + s + ": " + e.what());
      }
      if (only == method) policy::set_assignment(&c, s.substr(colon + 1));
      continue;
    }
    policy::set_assignment(&c, s);
  }
  return c;
}

bool uses_prior(const policy::TrainConfig& c) { return c.use_context || c.beta != 0.0; }

std::string prior_tag(const std::string& prior) {
  if (prior == "paper-true") return "true";
  if (prior == "paper-misspecified") return "mis";
  return std::filesystem::path(prior).stem().string();
}


policy::TrainConfig planned_run(policy::TrainConfig c, int seed, const std::string& out) {
  c.seed = static_cast<std::uint64_t>(seed);
  if (!uses_prior(c)) c.prior_graph = "paper-misspecified";
  c.out = run_dir(out, c);
  return c;
}

std::string eval_file(const policy::EvalOptions& e) {
  std::string name = "eval-" + e.suite;
  if (e.suite == "UM") name += "-split" + std::to_string(e.heldout_split);
  if (e.suite == "PM") name += "-" + prior_tag(e.prior.empty() ? "paper-misspecified" : e.prior);
  return name + ".json";
}

const std::vector<std::string>& corruption_kinds() {
  static const std::vector<std::string> k = {"link-flip", "severity", "row-perm", "col-perm",
                                             "joint"};
  return k;
}

std::string corrupted_prior_path(const std::string& out, const std::string& kind) {
  return out + "/priors/corrupt-" + kind + ".json";
}

policy::TrainConfig calibration_run(const ReproducePreset& preset,
                                    const ReproduceOptions& options) {
  return base_config("fmea-net", preset, options);
}

TableSpec table_spec(const std::string& id, const ReproducePreset& p,
                     const ReproduceOptions& o) {
  if (id == "II") return table_ii(p, o);
  if (id == "III") return table_iii(p, o);
  if (id == "IV") return table_iv(p, o);
  if (id == "V") return table_v(p, o);
  if (id == "VI") return table_vi(p, o);
  if (id == "IX") return table_ix(p, o);
  throw std::invalid_argument("table " + id + " has no cell specification (VII and VIII are "
                              "written from the calibrated tables)");
}

}  // namespace fmea::experiments::internal
