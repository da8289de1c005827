#include "fmea/policy/config.hpp"

#include "fmea/env/config.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/strict_json.hpp"
#include "fmea/semantics/suggest.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace fmea::policy {
namespace {

using nlohmann::json;

template <typename T>
std::string to_text(const T& v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

const ConfigField* find_field(const std::string& key) {
  for (const auto& f : config_fields()) {
    if (f.name == key) return &f;
  }
  return nullptr;
}

[[noreturn]] void unknown_key(const std::string& where, const std::string& key) {
  std::vector<std::string> names;
  for (const auto& f : config_fields()) names.push_back(f.name);
  const auto best = semantics::closest_name(key, names);
  throw std::invalid_argument(where + "unknown key '" + key + "'" +
                              (best ? " (did you mean '" + *best + "'?)" : ""));
}

}  // namespace

const std::vector<ConfigField>& config_fields() {
  using C = TrainConfig;
  static const std::vector<ConfigField> fields = {
      {"method", &C::method}, {"seed", &C::seed}, {"total_agent_steps", &C::total_agent_steps},
      {"out", &C::out}, {"threads", &C::threads}, {"log_every", &C::log_every},
      {"checkpoint_every", &C::checkpoint_every}, {"width", &C::width}, {"height", &C::height},
      {"num_agents", &C::num_agents}, {"density", &C::density},
      {"layout", &C::layout}, {"rooms", &C::rooms}, {"t_max", &C::t_max},
      {"coverage_threshold", &C::coverage_threshold}, {"world_graph", &C::world_graph},
      {"prior_graph", &C::prior_graph}, {"observation_noise", &C::observation_noise},
      {"actuation_noise", &C::actuation_noise}, {"r_obs", &C::r_obs}, {"r_com", &C::r_com},
      {"frontier_features", &C::frontier_features},
      {"map_file", &C::map_file}, {"effect_kinds", &C::effect_kinds},
      {"num_envs", &C::num_envs},
      {"rollout_steps", &C::rollout_steps}, {"gamma", &C::gamma},
      {"gae_lambda", &C::gae_lambda}, {"clip", &C::clip}, {"value_clip", &C::value_clip},
      {"entropy_coef", &C::entropy_coef}, {"value_coef", &C::value_coef},
      {"max_grad_norm", &C::max_grad_norm}, {"actor_lr", &C::actor_lr},
      {"critic_lr", &C::critic_lr}, {"epochs", &C::epochs}, {"minibatch", &C::minibatch},
      {"normalize_advantages", &C::normalize_advantages},
      {"value_normalization", &C::value_normalization}, {"hidden", &C::hidden},
      {"actor_gru", &C::actor_gru}, {"gru_chunk", &C::gru_chunk},
      {"view_centre", &C::view_centre}, {"centralized_critic", &C::centralized_critic},
      {"state_encoder_channels", &C::state_encoder_channels},
      {"state_encoder", &C::state_encoder},
      {"normalize_reward", &C::normalize_reward},
      {"use_context", &C::use_context},
      {"use_tables", &C::use_tables}, {"severity_weights", &C::severity_weights},
      {"calibrate", &C::calibrate}, {"per_target_belief", &C::per_target_belief},
      {"context_grad", &C::context_grad}, {"beta", &C::beta},
      {"shaping_reference", &C::shaping_reference}, {"penalty_beta", &C::penalty_beta},
      {"shaping_warmup", &C::shaping_warmup},
      {"cause_loss_coef", &C::cause_loss_coef}, {"calib_prior_strength", &C::calib_prior_strength}, {"lambda_kl", &C::lambda_kl},
      {"tau_conf", &C::tau_conf}, {"calib_max_step", &C::calib_max_step},
      {"calib_buffer", &C::calib_buffer}, {"constraint", &C::constraint},
      {"cost_limit", &C::cost_limit},
      {"cost_gamma", &C::cost_gamma}, {"lagrange_lr", &C::lagrange_lr},
      {"lagrange_init", &C::lagrange_init}, {"kl_threshold", &C::kl_threshold},
      {"cg_iters", &C::cg_iters}, {"cg_damping", &C::cg_damping},
      {"line_search_steps", &C::line_search_steps},
      {"line_search_fraction", &C::line_search_fraction},
  };
  return fields;
}

const char* constraint_name(ConstraintKind kind) {
  switch (kind) {
    case ConstraintKind::kNone: return "none";
    case ConstraintKind::kLagrangian: return "lagrangian";
    case ConstraintKind::kTrustRegion: return "trust-region";
  }
  return "?";
}

ConstraintKind parse_constraint(const std::string& text) {
  for (auto kind : {ConstraintKind::kNone, ConstraintKind::kLagrangian,
                    ConstraintKind::kTrustRegion}) {
    if (text == constraint_name(kind)) return kind;
  }
  throw std::invalid_argument("constraint '" + text +
                              "' is not one of none, lagrangian, trust-region");
}

const std::vector<std::string>& method_names() {
  static const std::vector<std::string> names = {
      "task-only", "scalar-penalty", "static-fmea", "fmea-net", "ablation-no-tables",
      "ablation-no-severity", "macpo", "mappo-lagrangian"};
  return names;
}

void apply_method(TrainConfig* c, const std::string& method) {
  if (std::find(method_names().begin(), method_names().end(), method) == method_names().end()) {
    std::string list;
    for (const auto& n : method_names()) list += (list.empty() ? "" : ", ") + n;
    throw std::invalid_argument("unknown method '" + method + "' (expected one of: " + list + ")");
  }
  c->method = method;
  const bool fmea = method == "static-fmea" || method == "fmea-net" ||
                    method == "ablation-no-tables" || method == "ablation-no-severity";
  c->use_context = fmea;
  c->use_tables = fmea && method != "ablation-no-tables";
  c->severity_weights = method != "ablation-no-severity";
  c->calibrate = method == "fmea-net";
  // With the task reward normalized (an episode's return is its safe coverage in [0, 1]), beta
  // rho is a share of the map: at 0.05 a move into a hazard of rho 0.3-0.6 costs 0.015-0.03 of
  // coverage, 1-2.5 cells of the quick 10x10 map and 5-10 of 20x20. The paper's 0.2 on this
  // reward made the team slow (the shaping outweighed a new cell for any believed risk above
  // about 0.07); 0.05 covered more, sooner, at no more violations (docs/training.md). The scalar
  // penalty charges the same in expectation without knowing the hazard: beta times the mean w_k
  // of the paper's prior (0.318), per violation.
  c->beta = fmea ? kDefaultBeta : 0.0;
  c->penalty_beta = method == "scalar-penalty" ? kDefaultBeta * 0.318 : 0.0;
  c->constraint = method == "macpo"              ? ConstraintKind::kTrustRegion
                  : method == "mappo-lagrangian" ? ConstraintKind::kLagrangian
                                                 : ConstraintKind::kNone;
}

std::vector<std::pair<std::string, std::string>> parse_effect_kinds(const std::string& text) {
  std::vector<std::pair<std::string, std::string>> pairs;
  if (text.empty()) return pairs;
  std::istringstream in(text);
  std::string entry;
  while (std::getline(in, entry, ',')) {
    const auto eq = entry.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == entry.size()) {
      throw std::invalid_argument("effect_kinds: '" + entry +
                                  "' is not effect_id=kind (e.g. abort=none)");
    }
    std::string id = entry.substr(0, eq), kind = entry.substr(eq + 1);
    try {
      env::parse_effect_kind(kind);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("effect_kinds: " + id + ": " + e.what());
    }
    for (const auto& p : pairs) {
      if (p.first == id) throw std::invalid_argument("effect_kinds: '" + id + "' named twice");
    }
    pairs.emplace_back(std::move(id), std::move(kind));
  }
  if (text.back() == ',') throw std::invalid_argument("effect_kinds: trailing ','");
  return pairs;
}

bool TrainConfig::is_valid(std::string* error) const {
  auto fail = [&](const std::string& what) {
    *error = what;
    return false;
  };
  if (std::find(method_names().begin(), method_names().end(), method) == method_names().end()) {
    return fail("method '" + method + "' is not a known method");
  }
  if (total_agent_steps <= 0) return fail("total_agent_steps must be > 0");
  if (threads < 1) return fail("threads must be >= 1, got " + to_text(threads));
  if (log_every < 1) return fail("log_every must be >= 1, got " + to_text(log_every));
  if (checkpoint_every < 0) return fail("checkpoint_every must be >= 0 (0 = only at the end)");
  if (width < 3 || height < 3) return fail("width and height must be >= 3");
  if (num_agents < 1) return fail("num_agents must be >= 1, got " + to_text(num_agents));
  if (density != "low" && density != "medium" && density != "high") {
    return fail("density must be low, medium or high, got '" + density + "'");
  }
  if (layout != "regions" && layout != "rooms") {
    return fail("layout must be regions or rooms, got '" + layout + "'");
  }
  if (!rooms.empty() && layout != "rooms") {
    return fail("rooms settings are given but layout is '" + layout + "' (set layout=rooms)");
  }
  if (t_max < 1) return fail("t_max must be >= 1");
  if (!(coverage_threshold > 0.0 && coverage_threshold <= 1.0)) {
    return fail("coverage_threshold must be in (0, 1], got " + to_text(coverage_threshold));
  }
  if (!(observation_noise >= 0.0 && observation_noise <= 1.0) ||
      !(actuation_noise >= 0.0 && actuation_noise <= 1.0)) {
    return fail("observation_noise and actuation_noise must be in [0, 1]");
  }
  try {
    parse_effect_kinds(effect_kinds);
  } catch (const std::invalid_argument& e) {
    return fail(e.what());
  }
  if (num_envs < 1 || rollout_steps < 1) return fail("num_envs and rollout_steps must be >= 1");
  auto unit = [](double x) { return x >= 0.0 && x <= 1.0; };
  if (!unit(gamma) || !unit(gae_lambda) || !unit(cost_gamma)) {
    return fail("gamma, gae_lambda and cost_gamma must be in [0, 1]");
  }
  if (!(clip > 0.0) || !(value_clip > 0.0)) return fail("clip and value_clip must be > 0");
  if (!(entropy_coef >= 0.0)) {
    return fail("entropy_coef must be >= 0, got " + to_text(entropy_coef));
  }
  if (!(value_coef > 0.0)) return fail("value_coef must be > 0, got " + to_text(value_coef));
  if (!(max_grad_norm > 0.0)) {
    return fail("max_grad_norm must be > 0, got " + to_text(max_grad_norm));
  }
  if (!(cause_loss_coef >= 0.0)) {
    return fail("cause_loss_coef must be >= 0, got " + to_text(cause_loss_coef));
  }
  if (!(lagrange_lr >= 0.0) || !(lagrange_init >= 0.0)) {
    return fail("lagrange_lr and lagrange_init must be >= 0");
  }
  if (!(actor_lr > 0.0) || !(critic_lr > 0.0)) return fail("actor_lr and critic_lr must be > 0");
  if (epochs < 1 || minibatch < 1) return fail("epochs and minibatch must be >= 1");
  if (hidden < 1) return fail("hidden must be >= 1");
  if (state_encoder_channels < 1) {
    return fail("state_encoder_channels must be >= 1, got " + to_text(state_encoder_channels));
  }
  if (state_encoder != "strided" && state_encoder != "patch") {
    return fail("state_encoder must be \"strided\" or \"patch\", got \"" + state_encoder + "\"");
  }
  if (gru_chunk < 1) return fail("gru_chunk must be >= 1, got " + to_text(gru_chunk));
  if (actor_gru && rollout_steps % gru_chunk != 0) {
    return fail("actor_gru: gru_chunk (" + to_text(gru_chunk) + ") must divide rollout_steps (" +
                to_text(rollout_steps) + ")");
  }
  if (actor_gru && constraint == ConstraintKind::kTrustRegion) {
    return fail("actor_gru is not available with method macpo (constraint trust-region: its "
                "per-agent trust-region step acts on feedforward heads)");
  }
  if (!(beta >= 0.0) || !(penalty_beta >= 0.0)) return fail("beta and penalty_beta must be >= 0");
  if (shaping_warmup < 0) {
    return fail("shaping_warmup must be >= 0 (agent-steps), got " + to_text(shaping_warmup));
  }
  if (shaping_reference != "none" && shaping_reference != "cheapest-cause") {
    return fail("shaping_reference must be \"none\" or \"cheapest-cause\", got \"" +
                shaping_reference + "\"");
  }
  if (!(lambda_kl >= 0.0)) return fail("lambda_kl must be >= 0");
  if (!(calib_prior_strength >= 0.0)) return fail("calib_prior_strength must be >= 0");
  if (!unit(tau_conf)) return fail("tau_conf must be in [0, 1], got " + to_text(tau_conf));
  if (!(calib_max_step > 0.0)) return fail("calib_max_step must be > 0");
  if (calib_buffer < 1) return fail("calib_buffer must be >= 1");
  if (!(cost_limit >= 0.0)) return fail("cost_limit must be >= 0");
  if (!(kl_threshold > 0.0) || cg_iters < 1 || !(cg_damping >= 0.0) || line_search_steps < 1 ||
      !(line_search_fraction > 0.0 && line_search_fraction < 1.0)) {
    return fail("trust region: kl_threshold > 0, cg_iters >= 1, cg_damping >= 0, "
                "line_search_steps >= 1, 0 < line_search_fraction < 1");
  }
  return true;
}

void set_field(TrainConfig* config, const std::string& key, const std::string& value) {
  const ConfigField* f = find_field(key);
  if (!f) unknown_key("--set: ", key);
  auto bad = [&](const char* type) {
    throw std::invalid_argument("--set " + key + "=" + value + ": expected " + type);
  };
  std::visit(
      [&](auto member) {
        using T = std::remove_reference_t<decltype(config->*member)>;
        auto& field = config->*member;
        if constexpr (std::is_same_v<T, std::string>) {
          field = value;
        } else if constexpr (std::is_same_v<T, ConstraintKind>) {
          try {
            field = parse_constraint(value);
          } catch (const std::invalid_argument&) {
            bad("none, lagrangian or trust-region");
          }
        } else if constexpr (std::is_same_v<T, bool>) {
          if (value == "true" || value == "1") {
            field = true;
          } else if (value == "false" || value == "0") {
            field = false;
          } else {
            bad("true or false");
          }
        } else {
          // istream's unsigned extraction takes "-1" and wraps it: refuse a sign there.
          const bool sign = !value.empty() && value.front() == '-';
          std::istringstream in(value);
          T parsed{};
          in >> parsed;
          if (in.fail() || !in.eof() || (std::is_unsigned_v<T> && sign)) {
            bad(std::is_floating_point_v<T> ? "a finite number"
                : std::is_unsigned_v<T>     ? "an integer in [0, 2^64)"
                                            : "an integer in range");
          }
          if constexpr (std::is_floating_point_v<T>) {
            if (!std::isfinite(parsed)) bad("a finite number");
          }
          field = parsed;
        }
      },
      f->member);
}

void set_assignment(TrainConfig* config, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw std::invalid_argument("--set '" + assignment + "': expected key=value");
  }
  const std::string key = assignment.substr(0, eq);
  const std::string value = assignment.substr(eq + 1);
  if (key == "method") {
    apply_method(config, value);
    return;
  }
  set_field(config, key, value);
}

nlohmann::json config_to_json(const TrainConfig& config) {
  json j = json::object();
  for (const auto& f : config_fields()) {
    std::visit(
        [&](auto member) {
          using T = std::remove_cvref_t<decltype(config.*member)>;
          if constexpr (std::is_same_v<T, ConstraintKind>) {
            j[f.name] = constraint_name(config.*member);
          } else {
            j[f.name] = config.*member;
          }
        },
        f.member);
  }
  return j;
}

void apply_json(TrainConfig* config, const nlohmann::json& object, const std::string& source) {
  if (!object.is_object()) throw std::invalid_argument(source + ": expected a JSON object");
  for (const auto& item : object.items()) {
    // Named references, not a structured binding: clang 15 (the fuzz build) cannot capture one.
    const std::string& key = item.key();
    const json& value = item.value();
    const ConfigField* f = find_field(key);
    if (!f) unknown_key(source + ": ", key);
    std::visit(
        [&](auto member) {
          using T = std::remove_reference_t<decltype(config->*member)>;
          const bool ok = std::is_same_v<T, std::string> ||
                                  std::is_same_v<T, ConstraintKind>
                              ? value.is_string()
                          : std::is_same_v<T, bool>        ? value.is_boolean()
                          : std::is_floating_point_v<T>    ? value.is_number()
                                                           : value.is_number_integer();
          if (!ok) {
            throw std::invalid_argument(source + ": key '" + key + "' has the wrong type (" +
                                        value.type_name() + ")");
          }
          if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
            // get<T>() of an integer out of T's range wraps (4294967298 as an int is 2).
            bool fits = false;
            if constexpr (std::is_unsigned_v<T>) {
              static_assert(std::is_same_v<T, std::uint64_t>);
              fits = semantics::json_uint64(value).has_value();
            } else {
              fits = semantics::json_int_in(value, std::numeric_limits<T>::min(),
                                            std::numeric_limits<T>::max())
                         .has_value();
            }
            if (!fits) {
              throw std::invalid_argument(source + ": key '" + key + "': " + value.dump() +
                                          " is out of range (expected an integer in [" +
                                          std::to_string(std::numeric_limits<T>::min()) + ", " +
                                          std::to_string(std::numeric_limits<T>::max()) + "])");
            }
          }
          if constexpr (std::is_same_v<T, ConstraintKind>) {
            try {
              config->*member = parse_constraint(value.get<std::string>());
            } catch (const std::invalid_argument& e) {
              throw std::invalid_argument(source + ": key '" + key + "': " + e.what());
            }
          } else {
            config->*member = value.get<T>();
          }
        },
        f->member);
  }
}

TrainConfig config_from_json(const nlohmann::json& j, const std::string& source) {
  TrainConfig c;
  if (j.is_object() && j.contains("method")) {
    if (!j["method"].is_string()) {
      throw std::invalid_argument(source + ": 'method' must be a string");
    }
    apply_method(&c, j["method"].get<std::string>());
  }
  apply_json(&c, j, source);
  return c;
}

TrainConfig load_config_file(const std::string& path) {
  semantics::require_regular_file(path);  // stat before open: a FIFO would block the open
  return config_from_json(
      semantics::parse_json_strict(semantics::read_input_file(path, 1 << 20), path), path);
}

}  // namespace fmea::policy
