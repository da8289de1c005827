// `fmeanet graph validate|show|dot|query|corrupt`.
#include "commands.hpp"
#include "values.hpp"

#include "fmea/semantics/corruption.hpp"
#include "fmea/semantics/inference.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/strict_json.hpp"
#include "fmea/semantics/tables.hpp"

#include <cstdint>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

namespace fmea::cli {
namespace {

using namespace fmea::semantics;

// "a=0.2,b=0.8" over the cause ids -> a belief vector (must sum to 1).
Vector parse_cause_vector(const std::string& text, const Schema& schema, const std::string& flag) {
  Vector v = Vector::Zero(schema.num_causes());
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto eq = item.find('=');
    if (eq == std::string::npos) {
      throw CliError(flag + ": '" + item + "' is not of the form cause=p");
    }
    const std::string id = item.substr(0, eq);
    auto c = schema.cause_index(id);
    if (!c) throw CliError(flag + ": unknown cause '" + id + "'");
    // The whole value, finite: "1abc" is not 1 and "nan" is not a probability.
    const auto p = parse_finite_double(item.substr(eq + 1));
    if (!p) {
      throw CliError(flag + ": p of '" + id + "' is '" + item.substr(eq + 1) +
                     "', expected a finite number");
    }
    if (*p < 0.0) throw CliError(flag + ": p of '" + id + "' is negative");
    v[*c] = *p;
  }
  if (std::abs(v.sum() - 1.0) > 1e-6) {
    std::ostringstream o;
    o << flag << ": probabilities sum to " << v.sum() << ", expected 1";
    throw CliError(o.str());
  }
  return v;
}

void print_distribution(const std::string& title, const Vector& p,
                        const std::vector<std::string>& ids) {
  std::cout << title << "\n";
  std::size_t w = 0;
  for (const auto& id : ids) w = std::max(w, id.size());
  std::vector<int> order(p.size());
  for (int i = 0; i < p.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return p[a] > p[b]; });
  for (int i : order) {
    std::cout << "  " << std::left << std::setw(static_cast<int>(w)) << ids[i] << "  "
              << std::right << std::fixed << std::setprecision(4) << p[i] << "\n";
  }
}

struct GraphArgs {
  std::string file;
  std::string observe;
  std::string prior;
  std::string belief;
  std::string kind;
  std::uint64_t seed = 0;
  std::string out;
  CorruptionOptions corruption;
};

}  // namespace

void register_graph_commands(CLI::App& app) {
  auto args = std::make_shared<GraphArgs>();
  auto* graph = app.add_subcommand("graph", "Validate, show, draw, query and corrupt FMEA graphs");
  graph->require_subcommand(1);

  auto* validate = graph->add_subcommand("validate", "Check a graph file; exit 0 if it is valid");
  validate->add_option("file", args->file, "graph JSON file or preset name")->required();
  validate->callback([args] {
    const FmeaGraph g = load_graph_or_preset(args->file);
    std::cout << args->file << ": ok (" << g.causes().size() << " causes, " << g.modes().size()
              << " modes, " << g.effects().size() << " effects, " << g.num_links()
              << " links)\n";
  });

  auto* show = graph->add_subcommand("show", "Print the tables and the FMEA risk ranking");
  show->add_option("file", args->file, "graph JSON file or preset name")->required();
  show->callback([args] {
    const Tables t = tables_from_graph(load_graph_or_preset(args->file));
    std::cout << "graph " << (t.schema.name.empty() ? args->file : t.schema.name) << "\n\n"
              << format_tables(t) << "\nFMEA worksheet (S = severity, O = P(m|c) P(e|m)):\n"
              << format_ranking(t, fmea_ranking(t));
  });

  auto* dot = graph->add_subcommand("dot", "Write the graph in Graphviz DOT to stdout");
  dot->add_option("file", args->file, "graph JSON file or preset name")->required();
  dot->callback([args] { std::cout << load_graph_or_preset(args->file).to_dot(); });

  auto* query = graph->add_subcommand(
      "query", "Diagnosis (--observe) or forward propagation and risk attribution (--belief)");
  query->add_option("file", args->file, "graph JSON file or preset name")->required();
  auto* observe = query->add_option("--observe", args->observe,
                                    "observation: mode=ID or effect=ID");
  query->add_option("--prior", args->prior,
                    "cause prior as cause=p,cause=p,... (default uniform)");
  auto* belief = query->add_option("--belief", args->belief,
                                   "cause belief as cause=p,... to propagate and attribute");
  observe->excludes(belief);
  query->callback([args] {
    const Tables t = tables_from_graph(load_graph_or_preset(args->file));
    const auto& s = t.schema;
    if (!args->belief.empty()) {
      const Vector b = parse_cause_vector(args->belief, s, "--belief");
      const Beliefs r = forward(t, b.transpose());
      print_distribution("P(M)", r.mode_belief.row(0).transpose(), s.mode_ids);
      print_distribution("P(E)", r.effect_belief.row(0).transpose(), s.effect_ids);
      std::cout << "risk rho = " << std::setprecision(4) << r.risk[0] << "\n"
                << "risk attribution (top paths):\n";
      const auto paths = attribute_risk(t, b);
      for (std::size_t i = 0; i < paths.size() && i < 10; ++i) {
        const auto& p = paths[i];
        std::cout << "  " << s.cause_ids[p.cause] << " -> " << s.mode_ids[p.mode] << " -> "
                  << s.effect_ids[p.effect] << "  " << std::fixed << std::setprecision(1)
                  << 100.0 * p.share << "%\n";
      }
      return;
    }
    if (args->observe.empty()) throw CliError("graph query: give --observe or --belief");
    const Vector prior = args->prior.empty()
                             ? Vector(Vector::Constant(s.num_causes(), 1.0 / s.num_causes()))
                             : parse_cause_vector(args->prior, s, "--prior");
    const auto eq = args->observe.find('=');
    const std::string what = args->observe.substr(0, eq);
    const std::string id = eq == std::string::npos ? "" : args->observe.substr(eq + 1);
    if (what == "mode") {
      auto m = s.mode_index(id);
      if (!m) throw CliError("--observe: unknown mode '" + id + "'");
      const Posterior pc = cause_given_mode(t, prior, *m);
      if (!pc.ok) throw CliError("mode '" + id + "' has probability 0 under this prior");
      std::cout << "P(mode = " << id << ") = " << std::setprecision(4) << pc.evidence << "\n";
      print_distribution("P(C | mode = " + id + ")", pc.posterior, s.cause_ids);
    } else if (what == "effect") {
      auto e = s.effect_index(id);
      if (!e) throw CliError("--observe: unknown effect '" + id + "'");
      const Posterior pc = cause_given_effect(t, prior, *e);
      if (!pc.ok) throw CliError("effect '" + id + "' has probability 0 under this prior");
      const Posterior pm = mode_given_effect(t, prior, *e);
      std::cout << "P(effect = " << id << ") = " << std::setprecision(4) << pc.evidence << "\n";
      print_distribution("P(C | effect = " + id + ")", pc.posterior, s.cause_ids);
      print_distribution("P(M | effect = " + id + ")", pm.posterior, s.mode_ids);
    } else {
      throw CliError("--observe: expected mode=ID or effect=ID, got '" + args->observe + "'");
    }
  });

  auto* corrupt_cmd = graph->add_subcommand("corrupt", "Write a corrupted copy of a graph");
  corrupt_cmd->add_option("file", args->file, "graph JSON file or preset name")->required();
  corrupt_cmd->add_option("--kind", args->kind, "link-flip, severity, row-perm, col-perm, joint")
      ->required();
  corrupt_cmd->add_option("--seed", args->corruption.seed, "random seed")
      ->check(unsigned_in(0, UINT64_MAX))
      ->capture_default_str();
  corrupt_cmd->add_option("--flip-rows", args->corruption.flip_rows, "link-flip: rows to flip")
      ->check(integer_in(0, INT32_MAX))
      ->capture_default_str();
  corrupt_cmd->add_option("--severity-factor", args->corruption.severity_factor,
                          "severity: factors in [1/f, f]")
      ->check(finite_number())
      ->capture_default_str();
  corrupt_cmd->add_option("--permute-count", args->corruption.permute_count,
                          "row-perm/col-perm: how many rows/columns (0 = all)")
      ->check(integer_in(0, INT32_MAX))
      ->capture_default_str();
  corrupt_cmd->add_option("--out", args->out, "output graph JSON")->required();
  corrupt_cmd->callback([args] {
    refuse_outputs_over_inputs({{args->out, "--out"}}, {{args->file, "the input graph"}});
    refuse_non_regular_output(args->out, "--out");
    CorruptionKind kind;
    try {
      kind = parse_corruption_kind(args->kind);
    } catch (const std::invalid_argument& e) {
      throw CliError(std::string("--kind: ") + e.what());
    }
    const Tables t = tables_from_graph(load_graph_or_preset(args->file));
    CorruptionResult r;
    try {
      r = corrupt(t, kind, args->corruption);
    } catch (const std::invalid_argument& e) {
      throw CliError(std::string("graph corrupt: ") + e.what());
    }
    FmeaGraph g = graph_from_tables(r.tables);
    g.set_name(corrupted_name(t.schema.name, kind, args->corruption.seed));
    // Never write a graph that `graph validate` would refuse.
    try {
      g.validate();
    } catch (const GraphError& e) {
      throw CliError(std::string("graph corrupt: the corrupted graph does not validate, not "
                                 "written:\n") + e.what());
    }
    save_graph(g, args->out);
    std::cout << r.description << "\n" << r.changed.size() << " entries changed; wrote "
              << args->out << "\n";
  });
}

}  // namespace fmea::cli
