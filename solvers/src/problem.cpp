#include "problem.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <map>
#include <numeric>

namespace fmea::solvers::internal {
namespace {

class UnionFind {
 public:
  explicit UnionFind(int n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0); }
  int find(int x) {
    while (parent_[x] != x) x = parent_[x] = parent_[parent_[x]];
    return x;
  }
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent_[std::max(a, b)] = std::min(a, b);
  }

 private:
  std::vector<int> parent_;
};

Row make_row(bool cm, int index, const Matrix& prior, const semantics::Support& support,
             double floor, double accuracy, double beta) {
  Row row;
  row.cm = cm;
  row.index = index;
  for (Eigen::Index k = 0; k < support.cols(); ++k) {
    if (support(index, k)) row.cols.push_back(static_cast<int>(k));
  }
  row.anchor.resize(row.size());
  for (int j = 0; j < row.size(); ++j) row.anchor[j] = std::max(prior(index, row.cols[j]), floor);
  row.anchor /= row.anchor.sum();
  row.counts = Eigen::VectorXd::Zero(row.size());
  row.expected = Eigen::VectorXd::Zero(row.size());
  row.accuracy = accuracy;
  row.beta = beta;
  return row;
}

}  // namespace

Problem::Problem(const Tables& prior, const EventStatistics& stats,
                 const CalibrationOptions& options)
    : num_causes_(prior.num_causes()),
      num_modes_(prior.num_modes()),
      num_effects_(prior.num_effects()),
      mode_accuracy_(options.mode_accuracy),
      mode_beta_((1.0 - options.mode_accuracy) / std::max(1, prior.num_modes())),
      effect_accuracy_(options.effect_accuracy),
      effect_beta_((1.0 - options.effect_accuracy) / std::max(1, prior.num_effects())),
      cm_support_(prior.cm_support),
      me_support_(prior.me_support) {
  assert(stats.num_causes() == num_causes_ && stats.num_modes() == num_modes_ &&
         stats.num_effects() == num_effects_);
  rows_.reserve(num_causes_ + num_modes_);
  for (int c = 0; c < num_causes_; ++c) {
    rows_.push_back(make_row(true, c, prior.w_cm, cm_support_, options.prior_floor,
                             mode_accuracy_, mode_beta_));
  }
  for (int m = 0; m < num_modes_; ++m) {
    rows_.push_back(make_row(false, m, prior.w_me, me_support_, options.prior_floor,
                             effect_accuracy_, effect_beta_));
  }
  for (const Row& row : rows_) {
    std::vector<int>& slots = slot_.emplace_back(row.cm ? num_modes_ : num_effects_, -1);
    for (int j = 0; j < row.size(); ++j) slots[row.cols[j]] = j;
  }
  u_.resize(num_modes_);
  k_.resize(num_modes_);
  v_.resize(num_modes_);

  // With exact mode reports (or the factorized noise model) an event reporting mode and effect
  // splits into a w_cm term and a w_me term; otherwise the true mode is summed out.
  const bool split = mode_accuracy_ == 1.0 || options.noise_model == NoiseModel::kFactorized;

  auto mode_term = [&](const std::vector<std::pair<int, double>>& belief, int mode, double w) {
    if (belief.size() == 1 && belief[0].second == 1.0) {
      const int c = belief[0].first;
      if (cm_support_(c, mode)) {
        add_row_count(row_of_cause(c), mode, w);
      } else {
        constant_data_ -= w * std::log(mode_beta_);
      }
    } else {
      add_term(w, belief, mode, -1);
    }
  };
  auto mode_possible = [&](const std::vector<std::pair<int, double>>& belief, int mode) {
    return mode_beta_ > 0.0 || possible(belief, mode, -1);
  };
  auto classify = [&](const std::vector<std::pair<int, double>>& belief, int mode, int effect,
                      double w, std::size_t n) {
    bool ok = false;
    if (effect < 0) {
      ok = mode_possible(belief, mode);
      if (ok) mode_term(belief, mode, w);
    } else if (mode >= 0 && split) {
      ok = mode_possible(belief, mode) && (me_support_(mode, effect) || effect_beta_ > 0.0);
      if (ok) {
        mode_term(belief, mode, w);
        if (me_support_(mode, effect)) {
          add_row_count(row_of_mode(mode), effect, w);
        } else {
          constant_data_ -= w * std::log(effect_beta_);
        }
      }
    } else {
      ok = possible(belief, mode, effect);
      if (ok) add_term(w, belief, mode, effect);
    }
    if (ok) {
      summary_.data_weight += w;
      summary_.events_in_data += n;
    } else {
      summary_.events_impossible += n;
    }
  };

  std::vector<std::pair<int, double>> one_hot(1);
  for (int c = 0; c < num_causes_; ++c) {
    one_hot[0] = {c, 1.0};
    for (int m = -1; m < num_modes_; ++m) {
      for (int e = -1; e < num_effects_; ++e) {
        if (m < 0 && e < 0) continue;
        const std::uint32_t n = stats.events_in(c, m, e);
        if (n == 0) continue;
        classify(one_hot, m, e, stats.count(c, m, e), n);
      }
    }
  }
  for (const BeliefPattern& p : stats.belief_patterns()) {
    classify(p.belief, p.mode, p.effect, p.weight, p.events);
  }

  summary_.prior_strength =
      options.lambda_kl ? *options.lambda_kl * summary_.data_weight : options.prior_strength;
  build_blocks();
}

void Problem::add_row_count(int row, int col, double weight) {
  Row& r = rows_[row];
  assert(slot(row, col) >= 0);
  r.counts[slot(row, col)] += weight;
  r.data_weight += weight;
}

int Problem::add_term(double weight, const std::vector<std::pair<int, double>>& belief, int mode,
                      int effect) {
  CoupledTerm t;
  t.weight = weight;
  t.belief_begin = static_cast<int>(beliefs_.size());
  beliefs_.insert(beliefs_.end(), belief.begin(), belief.end());
  t.belief_end = static_cast<int>(beliefs_.size());
  t.mode = mode;
  t.effect = effect;
  terms_.push_back(t);
  return static_cast<int>(terms_.size()) - 1;
}

bool Problem::possible(const std::vector<std::pair<int, double>>& belief, int mode,
                       int effect) const {
  for (const auto& [c, b] : belief) {
    if (!(b > 0.0)) continue;
    for (int m : rows_[row_of_cause(c)].cols) {
      const bool k = mode < 0 || m == mode || mode_beta_ > 0.0;
      const bool v = effect < 0 || me_support_(m, effect) || effect_beta_ > 0.0;
      if (k && v) return true;
    }
  }
  return false;
}

void Problem::build_blocks() {
  UnionFind uf(static_cast<int>(rows_.size()));
  std::vector<char> touched(num_modes_);
  for (const CoupledTerm& t : terms_) {
    const int first = row_of_cause(beliefs_[t.belief_begin].first);
    std::fill(touched.begin(), touched.end(), 0);
    for (int i = t.belief_begin; i < t.belief_end; ++i) {
      const int c = beliefs_[i].first;
      uf.unite(first, row_of_cause(c));
      if (t.effect < 0) continue;
      for (int m : rows_[row_of_cause(c)].cols) {
        if (t.mode < 0 || m == t.mode || mode_beta_ > 0.0) touched[m] = 1;
      }
    }
    for (int m = 0; m < num_modes_; ++m) {
      if (touched[m]) uf.unite(first, row_of_mode(m));
    }
    for (int i = t.belief_begin; i < t.belief_end; ++i) {
      rows_[row_of_cause(beliefs_[i].first)].in_terms = true;
    }
    for (int m = 0; m < num_modes_; ++m) {
      if (touched[m]) rows_[row_of_mode(m)].in_terms = true;
    }
  }
  std::map<int, int> block_of_root;
  for (int r = 0; r < static_cast<int>(rows_.size()); ++r) {
    const int root = uf.find(r);
    auto [it, inserted] = block_of_root.emplace(root, static_cast<int>(blocks_.size()));
    if (inserted) blocks_.emplace_back();
    Block& b = blocks_[it->second];
    Row& row = rows_[r];
    row.block = it->second;
    b.rows.push_back(r);
    b.data_weight += row.data_weight;
    if (row.is_free()) {
      ++b.num_free_rows;
      b.num_entries += row.size();
    }
  }
  for (int i = 0; i < static_cast<int>(terms_.size()); ++i) {
    CoupledTerm& t = terms_[i];
    t.block = rows_[row_of_cause(beliefs_[t.belief_begin].first)].block;
    blocks_[t.block].terms.push_back(i);
    blocks_[t.block].data_weight += t.weight;
  }
  for (Block& b : blocks_) {
    b.scale = std::max(1.0, b.data_weight + summary_.prior_strength * b.num_free_rows);
  }
}

ObjectiveValue Problem::evaluate(const Block& block, const Matrix& w_cm, const Matrix& w_me,
                                 Matrix* g_cm, Matrix* g_me, bool surrogate) const {
  ObjectiveValue value;
  for (int r : block.rows) evaluate_row(rows_[r], w_cm, w_me, surrogate, &value, g_cm, g_me);
  if (!surrogate) {
    for (int t : block.terms) evaluate_term(terms_[t], w_cm, w_me, &value, g_cm, g_me);
  }
  value.total = value.data + value.anchor;
  return value;
}

ObjectiveValue Problem::evaluate_all(const Matrix& w_cm, const Matrix& w_me, Matrix* g_cm,
                                     Matrix* g_me) const {
  ObjectiveValue value;
  for (const Row& r : rows_) evaluate_row(r, w_cm, w_me, false, &value, g_cm, g_me);
  for (const CoupledTerm& t : terms_) evaluate_term(t, w_cm, w_me, &value, g_cm, g_me);
  value.data += constant_data_;
  value.total = value.data + value.anchor;
  return value;
}

void Problem::e_step(const Matrix& w_cm, const Matrix& w_me) {
  for (Row& row : rows_) row.expected.setZero();
  for (const CoupledTerm& t : terms_) {
    double va = 0.0;
    const double s = t.weight / term_probability(t, w_cm, w_me, &va);
    for (int i = t.belief_begin; i < t.belief_end; ++i) {
      const auto [c, b] = beliefs_[i];
      Row& row = rows_[row_of_cause(c)];
      for (int j = 0; j < row.size(); ++j) {
        const int m = row.cols[j];
        row.expected[j] += s * b * w_cm(c, m) * k_[m] * v_[m];
      }
    }
    if (t.effect < 0) continue;
    for (int m = 0; m < num_modes_; ++m) {
      const int j = slot(row_of_mode(m), t.effect);
      if (j >= 0) rows_[row_of_mode(m)].expected[j] += s * u_[m] * k_[m] * va * w_me(m, t.effect);
    }
  }
}

Block Problem::row_block(int r) const {
  const Row& row = rows_[r];
  Block b;
  b.rows = {r};
  b.num_free_rows = row.is_free() ? 1 : 0;
  b.num_entries = row.is_free() ? row.size() : 0;
  b.data_weight = row.data_weight + row.expected.sum();
  b.scale = std::max(1.0, b.data_weight + summary_.prior_strength * b.num_free_rows);
  return b;
}

void Problem::evaluate_row(const Row& row, const Matrix& w_cm, const Matrix& w_me,
                           bool surrogate, ObjectiveValue* value, Matrix* g_cm,
                           Matrix* g_me) const {
  const Matrix& w = row.cm ? w_cm : w_me;
  Matrix* g = row.cm ? g_cm : g_me;
  const double strength = summary_.prior_strength;
  for (int j = 0; j < row.size(); ++j) {
    const int col = row.cols[j];
    const double x = w(row.index, col);
    double grad = 0.0;
    const double n = row.counts[j];
    if (n > 0.0) {
      const double q = row.accuracy * x + row.beta;
      value->data -= n * std::log(q);
      grad -= n * row.accuracy / q;
    }
    if (surrogate && row.expected[j] > 0.0) {
      value->data -= row.expected[j] * std::log(x);
      grad -= row.expected[j] / x;
    }
    if (strength > 0.0) {
      const double log_ratio = std::log(x / row.anchor[j]);
      if (x > 0.0) value->anchor += strength * x * log_ratio;
      grad += strength * (log_ratio + 1.0);
    }
    if (g != nullptr) (*g)(row.index, col) += grad;
  }
}

double Problem::term_probability(const CoupledTerm& t, const Matrix& w_cm, const Matrix& w_me,
                                 double* va) const {
  u_.setZero();
  for (int i = t.belief_begin; i < t.belief_end; ++i) {
    const auto [c, b] = beliefs_[i];
    for (int m : rows_[row_of_cause(c)].cols) u_[m] += b * w_cm(c, m);
  }
  double p0 = 0.0, vb = 1.0;
  *va = 0.0;
  if (t.effect < 0) {  // mode only
    k_.setZero();
    k_[t.mode] = mode_accuracy_;
    p0 = mode_beta_;
  } else if (t.mode < 0) {  // effect only
    k_.setConstant(effect_accuracy_);
    *va = 1.0;
    vb = 0.0;
    p0 = effect_beta_;
  } else {  // both, true mode summed out
    k_.setConstant(mode_beta_);
    k_[t.mode] += mode_accuracy_;
    *va = effect_accuracy_;
    vb = effect_beta_;
  }
  double p = p0;
  for (int m = 0; m < num_modes_; ++m) {
    v_[m] = t.effect < 0 ? 1.0 : *va * w_me(m, t.effect) + vb;
    p += u_[m] * k_[m] * v_[m];
  }
  return p;
}

void Problem::evaluate_term(const CoupledTerm& t, const Matrix& w_cm, const Matrix& w_me,
                            ObjectiveValue* value, Matrix* g_cm, Matrix* g_me) const {
  double va = 0.0;
  const double p = term_probability(t, w_cm, w_me, &va);
  value->data -= t.weight * std::log(p);
  const double s = -t.weight / p;
  if (g_cm != nullptr) {
    for (int i = t.belief_begin; i < t.belief_end; ++i) {
      const auto [c, b] = beliefs_[i];
      for (int m : rows_[row_of_cause(c)].cols) (*g_cm)(c, m) += s * b * k_[m] * v_[m];
    }
  }
  if (g_me != nullptr && t.effect >= 0) {
    for (int m = 0; m < num_modes_; ++m) {
      if (me_support_(m, t.effect)) (*g_me)(m, t.effect) += s * u_[m] * k_[m] * va;
    }
  }
}

}  // namespace fmea::solvers::internal
