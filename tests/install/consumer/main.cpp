#include <fmea/semantics/inference.hpp>
#include <fmea/semantics/presets.hpp>

#include <cmath>
#include <iostream>

int main() {
  using namespace fmea::semantics;
  const Tables t = tables_from_graph(load_preset("paper-true"));
  const Vector uniform = Vector::Constant(t.num_causes(), 1.0 / t.num_causes());
  const Beliefs b = forward(t, uniform.transpose());
  const double expected = uniform.dot(t.cause_severity());
  if (std::abs(b.risk[0] - expected) > 1e-12) {
    std::cerr << "risk " << b.risk[0] << " != " << expected << "\n";
    return 1;
  }
  std::cout << "consumer ok: risk under a uniform cause belief = " << b.risk[0] << "\n";
  return 0;
}
