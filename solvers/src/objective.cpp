#include "fmea/solvers/objective.hpp"

#include "problem.hpp"

#include <stdexcept>

namespace fmea::solvers {

ObjectiveValue evaluate_objective(const semantics::Tables& tables, const semantics::Tables& prior,
                                  const EventStatistics& statistics,
                                  const CalibrationOptions& options, semantics::Matrix* grad_w_cm,
                                  semantics::Matrix* grad_w_me, DataSummary* summary) {
  std::string error;
  if (!options.is_valid(&error)) throw std::invalid_argument("calibration options: " + error);
  for (const auto* t : {&tables, &prior}) {
    const std::string problem = t->check(1e-6);
    if (!problem.empty()) {
      throw std::invalid_argument((t == &prior ? "prior: " : "tables: ") + problem);
    }
  }
  // Nodes first: check() made each table's shapes its schema's, and Eigen's != on supports of
  // different shapes is an assertion in Debug (make sanitize found it) and out of bounds in
  // Release.
  if (!tables.schema.same_nodes(prior.schema) || tables.cm_support != prior.cm_support ||
      tables.me_support != prior.me_support) {
    throw std::invalid_argument("tables and prior have different nodes or supports");
  }
  if (statistics.num_causes() != prior.num_causes() ||
      statistics.num_modes() != prior.num_modes() ||
      statistics.num_effects() != prior.num_effects()) {
    throw std::invalid_argument("event statistics do not have the prior's shape");
  }
  if (!(statistics.gating() == options.gating)) {
    throw std::invalid_argument("event statistics were gated differently from the options");
  }
  const internal::Problem problem(prior, statistics, options);
  if (grad_w_cm != nullptr) grad_w_cm->setZero(prior.num_causes(), prior.num_modes());
  if (grad_w_me != nullptr) grad_w_me->setZero(prior.num_modes(), prior.num_effects());
  if (summary != nullptr) *summary = problem.summary();
  return problem.evaluate_all(tables.w_cm, tables.w_me, grad_w_cm, grad_w_me);
}

}  // namespace fmea::solvers
