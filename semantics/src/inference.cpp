#include "fmea/semantics/inference.hpp"

#include <algorithm>
#include <charconv>
#include <cassert>
#include <iomanip>
#include <sstream>
#include <stdexcept>
#include <string>

namespace fmea::semantics {

Propagator::Propagator(const Tables& tables)
    : w_cm_(tables.w_cm), w_ce_(tables.w_cm * tables.w_me), cause_risk_(w_ce_ * tables.severity) {}

void Propagator::propagate(const Matrix& cause_belief, Beliefs* out) const {
  assert(cause_belief.cols() == w_cm_.rows() && "cause_belief has the wrong number of causes");
  out->mode_belief.resize(cause_belief.rows(), w_cm_.cols());
  out->effect_belief.resize(cause_belief.rows(), w_ce_.cols());
  out->risk.resize(cause_belief.rows());
  out->mode_belief.noalias() = cause_belief * w_cm_;
  out->effect_belief.noalias() = cause_belief * w_ce_;
  out->risk.noalias() = cause_belief * cause_risk_;
}

Beliefs Propagator::propagate(const Matrix& cause_belief) const {
  Beliefs b;
  propagate(cause_belief, &b);
  return b;
}

void Propagator::risk(const Matrix& cause_belief, Vector* out) const {
  assert(cause_belief.cols() == w_cm_.rows() && "cause_belief has the wrong number of causes");
  out->resize(cause_belief.rows());
  out->noalias() = cause_belief * cause_risk_;
}

Beliefs forward(const Tables& tables, const Matrix& cause_belief) {
  assert(cause_belief.cols() == tables.num_causes());
  Beliefs b;
  b.mode_belief = cause_belief * tables.w_cm;
  b.effect_belief = b.mode_belief * tables.w_me;
  b.risk = b.effect_belief * tables.severity;
  return b;
}

namespace {

Posterior normalized(Vector joint) {
  Posterior p;
  p.evidence = joint.sum();
  if (!(p.evidence > 0.0)) return p;
  p.ok = true;
  p.posterior = joint / p.evidence;
  return p;
}

}  // namespace

Posterior cause_given_mode(const Tables& tables, const Vector& cause_prior, int mode) {
  assert(mode >= 0 && mode < tables.num_modes());
  assert(cause_prior.size() == tables.num_causes());
  return normalized(cause_prior.cwiseProduct(tables.w_cm.col(mode)));
}

Posterior cause_given_effect(const Tables& tables, const Vector& cause_prior, int effect) {
  assert(effect >= 0 && effect < tables.num_effects());
  assert(cause_prior.size() == tables.num_causes());
  const Vector p_e_given_c = tables.w_cm * tables.w_me.col(effect);
  return normalized(cause_prior.cwiseProduct(p_e_given_c));
}

Posterior mode_given_effect(const Tables& tables, const Vector& cause_prior, int effect) {
  assert(effect >= 0 && effect < tables.num_effects());
  assert(cause_prior.size() == tables.num_causes());
  const Vector mode_prior = tables.w_cm.transpose() * cause_prior;
  return normalized(mode_prior.cwiseProduct(tables.w_me.col(effect)));
}

std::vector<PathAttribution> attribute_risk(const Tables& tables, const Vector& cause_belief) {
  assert(cause_belief.size() == tables.num_causes());
  std::vector<PathAttribution> paths;
  double risk = 0.0;
  for (int c = 0; c < tables.num_causes(); ++c) {
    for (int m = 0; m < tables.num_modes(); ++m) {
      for (int e = 0; e < tables.num_effects(); ++e) {
        const double prob = cause_belief[c] * tables.w_cm(c, m) * tables.w_me(m, e);
        if (prob <= 0.0) continue;
        PathAttribution a;
        a.cause = c;
        a.mode = m;
        a.effect = e;
        a.probability = prob;
        a.contribution = prob * tables.severity[e];
        risk += a.contribution;
        paths.push_back(a);
      }
    }
  }
  for (auto& a : paths) a.share = risk > 0.0 ? a.contribution / risk : 0.0;
  std::stable_sort(paths.begin(), paths.end(), [](const auto& x, const auto& y) {
    return x.contribution > y.contribution;
  });
  return paths;
}

RiskGradient risk_gradient(const Tables& tables, const Matrix& cause_belief) {
  assert(cause_belief.cols() == tables.num_causes());
  // rho_b = b W_CM W_ME s:  d/dW_CM = b^T (W_ME s)^T,  d/dW_ME = (b W_CM)^T s^T, summed over b.
  const Vector mode_risk = tables.w_me * tables.severity;
  const Vector cause_sum = cause_belief.colwise().sum().transpose();
  const Vector mode_sum = (cause_belief * tables.w_cm).colwise().sum().transpose();
  RiskGradient g;
  g.d_w_cm = cause_sum * mode_risk.transpose();
  g.d_w_me = mode_sum * tables.severity.transpose();
  return g;
}

std::vector<FmeaRow> fmea_ranking(const Tables& tables, const Vector* cause_prior) {
  std::vector<FmeaRow> rows;
  for (int c = 0; c < tables.num_causes(); ++c) {
    const double pc = cause_prior ? (*cause_prior)[c] : 1.0;
    for (int m = 0; m < tables.num_modes(); ++m) {
      for (int e = 0; e < tables.num_effects(); ++e) {
        const double o = pc * tables.w_cm(c, m) * tables.w_me(m, e);
        if (o <= 0.0) continue;
        rows.push_back({c, m, e, tables.severity[e], o, o * tables.severity[e]});
      }
    }
  }
  std::stable_sort(rows.begin(), rows.end(),
                   [](const auto& a, const auto& b) { return a.criticality > b.criticality; });
  return rows;
}

namespace {

std::size_t widest(const std::vector<std::string>& v, std::size_t at_least) {
  std::size_t w = at_least;
  for (const auto& s : v) w = std::max(w, s.size());
  return w;
}

void format_matrix(std::ostringstream& out, const char* title, const Matrix& w,
                   const std::vector<std::string>& rows, const std::vector<std::string>& cols,
                   int precision) {
  const std::size_t rw = widest(rows, std::string(title).size());
  const std::size_t cw = std::max<std::size_t>(widest(cols, 0), precision + 3);
  out << std::left << std::setw(static_cast<int>(rw)) << title;
  for (const auto& c : cols) out << "  " << std::right << std::setw(static_cast<int>(cw)) << c;
  out << "\n";
  for (Eigen::Index r = 0; r < w.rows(); ++r) {
    out << std::left << std::setw(static_cast<int>(rw)) << rows[r];
    for (Eigen::Index k = 0; k < w.cols(); ++k) {
      // to_chars: the same digits as std::fixed, several times faster on a 100k-row table.
      char buf[400];
      const auto [end, ec] =
          std::to_chars(buf, buf + sizeof buf, w(r, k), std::chars_format::fixed, precision);
      const std::size_t n = ec == std::errc() ? static_cast<std::size_t>(end - buf) : 0;
      out << "  ";
      for (std::size_t pad = n; pad < cw; ++pad) out.put(' ');
      out.write(buf, static_cast<std::streamsize>(n));
    }
    out << "\n";
  }
}

}  // namespace

std::string format_tables(const Tables& tables, int precision) {
  if (precision < 0 || precision > 17) {
    throw std::invalid_argument("format_tables: precision = " + std::to_string(precision) +
                                ", expected 0 to 17 digits");
  }
  std::ostringstream out;
  const auto& s = tables.schema;
  format_matrix(out, "P(M|C)", tables.w_cm, s.cause_ids, s.mode_ids, precision);
  out << "\n";
  format_matrix(out, "P(E|M)", tables.w_me, s.mode_ids, s.effect_ids, precision);
  out << "\n";
  format_matrix(out, "severity", tables.severity.transpose(), {"s"}, s.effect_ids, precision);
  out << "\n";
  const Vector cs = tables.cause_severity();
  format_matrix(out, "E[severity|C]", cs, s.cause_ids, {"risk"}, precision);
  return out.str();
}

std::string format_ranking(const Tables& tables, const std::vector<FmeaRow>& rows,
                           std::size_t limit) {
  const auto& s = tables.schema;
  // Rows of other tables (another graph's ranking) would index past these ids.
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const FmeaRow& r = rows[i];
    if (r.cause < 0 || r.cause >= tables.num_causes() || r.mode < 0 ||
        r.mode >= tables.num_modes() || r.effect < 0 || r.effect >= tables.num_effects()) {
      throw std::invalid_argument(
          "format_ranking: row " + std::to_string(i) + " is (cause " + std::to_string(r.cause) +
          ", mode " + std::to_string(r.mode) + ", effect " + std::to_string(r.effect) +
          "), expected indices of these tables (" + std::to_string(tables.num_causes()) + " x " +
          std::to_string(tables.num_modes()) + " x " + std::to_string(tables.num_effects()) + ")");
    }
  }
  std::ostringstream out;
  const std::size_t wc = widest(s.cause_ids, 5), wm = widest(s.mode_ids, 4),
                    we = widest(s.effect_ids, 6);
  out << std::left << std::setw(4) << "#" << std::setw(static_cast<int>(wc) + 2) << "cause"
      << std::setw(static_cast<int>(wm) + 2) << "mode" << std::setw(static_cast<int>(we) + 2)
      << "effect" << std::right << std::setw(9) << "S" << std::setw(11) << "O" << std::setw(12)
      << "S*O" << "\n";
  for (std::size_t i = 0; i < rows.size() && i < limit; ++i) {
    const auto& r = rows[i];
    out << std::left << std::setw(4) << (i + 1) << std::setw(static_cast<int>(wc) + 2)
        << s.cause_ids[r.cause] << std::setw(static_cast<int>(wm) + 2) << s.mode_ids[r.mode]
        << std::setw(static_cast<int>(we) + 2) << s.effect_ids[r.effect] << std::right
        << std::fixed << std::setprecision(3) << std::setw(9) << r.severity
        << std::setprecision(4) << std::setw(11) << r.occurrence << std::setw(12)
        << r.criticality << "\n";
  }
  if (rows.size() > limit) out << "... " << rows.size() - limit << " more chains\n";
  return out.str();
}

}  // namespace fmea::semantics
