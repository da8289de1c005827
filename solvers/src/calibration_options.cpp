#include "fmea/solvers/calibration_options.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace fmea::solvers {
namespace {

template <typename T>
bool fail(std::string* error, const char* name, T value, const char* expected) {
  if (error != nullptr) {
    std::ostringstream o;
    o << name << " = " << value << ": expected " << expected;
    *error = o.str();
  }
  return false;
}

}  // namespace

bool EventGating::is_valid(std::string* error) const {
  if (!(tau_conf >= 0.0 && tau_conf <= 1.0)) {
    return fail(error, "tau_conf", tau_conf, "a confidence in [0, 1]");
  }
  return true;
}

bool CalibrationOptions::is_valid(std::string* error) const {
  if (!(prior_strength >= 0.0 && std::isfinite(prior_strength))) {
    return fail(error, "prior_strength", prior_strength, "a finite number >= 0 (pseudo-events per row)");
  }
  if (lambda_kl && !(*lambda_kl >= 0.0 && std::isfinite(*lambda_kl))) {
    return fail(error, "lambda_kl", *lambda_kl, "a finite number >= 0");
  }
  if (!(prior_floor > 0.0 && prior_floor <= 0.01)) {
    return fail(error, "prior_floor", prior_floor, "a number in (0, 0.01]");
  }
  if (!gating.is_valid(error)) return false;
  if (!(mode_accuracy > 0.0 && mode_accuracy <= 1.0)) {
    return fail(error, "mode_accuracy", mode_accuracy, "a probability in (0, 1] (1: no noise)");
  }
  if (!(effect_accuracy > 0.0 && effect_accuracy <= 1.0)) {
    return fail(error, "effect_accuracy", effect_accuracy, "a probability in (0, 1] (1: no noise)");
  }
  if (!(max_step >= 0.0 && std::isfinite(max_step))) {
    return fail(error, "max_step", max_step, "a finite number >= 0 (0: unbounded)");
  }
  if (max_iterations < 1) return fail(error, "max_iterations", max_iterations, "at least 1");
  if (max_em_iterations < 1) {
    return fail(error, "max_em_iterations", max_em_iterations, "at least 1");
  }
  if (!(gradient_tolerance > 0.0 && std::isfinite(gradient_tolerance))) {
    return fail(error, "gradient_tolerance", gradient_tolerance, "a finite number > 0");
  }
  if (!(function_tolerance > 0.0 && std::isfinite(function_tolerance))) {
    return fail(error, "function_tolerance", function_tolerance, "a finite number > 0");
  }
  if (!(stationarity_tolerance > 0.0 && std::isfinite(stationarity_tolerance))) {
    return fail(error, "stationarity_tolerance", stationarity_tolerance, "a finite number > 0");
  }
  if (!(moved_threshold >= 0.0)) {
    return fail(error, "moved_threshold", moved_threshold, "a number >= 0");
  }
  return true;
}

std::string_view to_string(CalibrationBackend backend) {
  switch (backend) {
    case CalibrationBackend::kCeres: return "ceres";
    case CalibrationBackend::kNlopt: return "nlopt";
  }
  return "?";
}

std::string_view to_string(NloptAlgorithm algorithm) {
  switch (algorithm) {
    case NloptAlgorithm::kLbfgs: return "lbfgs";
    case NloptAlgorithm::kSlsqp: return "slsqp";
  }
  return "?";
}

std::string_view to_string(NoiseModel model) {
  switch (model) {
    case NoiseModel::kMarginal: return "marginal";
    case NoiseModel::kFactorized: return "factorized";
  }
  return "?";
}

std::string_view to_string(CoupledSolve solve) {
  switch (solve) {
    case CoupledSolve::kJoint: return "joint";
    case CoupledSolve::kEm: return "em";
  }
  return "?";
}

CoupledSolve parse_coupled_solve(std::string_view name) {
  if (name == "joint") return CoupledSolve::kJoint;
  if (name == "em") return CoupledSolve::kEm;
  throw std::invalid_argument("unknown coupled solve '" + std::string(name) +
                              "': expected joint or em");
}

CalibrationBackend parse_calibration_backend(std::string_view name) {
  if (name == "ceres") return CalibrationBackend::kCeres;
  if (name == "nlopt") return CalibrationBackend::kNlopt;
  throw std::invalid_argument("unknown solver '" + std::string(name) + "': expected ceres or nlopt");
}

NloptAlgorithm parse_nlopt_algorithm(std::string_view name) {
  if (name == "lbfgs") return NloptAlgorithm::kLbfgs;
  if (name == "slsqp") return NloptAlgorithm::kSlsqp;
  throw std::invalid_argument("unknown NLopt algorithm '" + std::string(name) +
                              "': expected lbfgs or slsqp");
}

NoiseModel parse_noise_model(std::string_view name) {
  if (name == "marginal") return NoiseModel::kMarginal;
  if (name == "factorized") return NoiseModel::kFactorized;
  throw std::invalid_argument("unknown noise model '" + std::string(name) +
                              "': expected marginal or factorized");
}

}  // namespace fmea::solvers
