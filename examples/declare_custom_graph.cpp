// Declares an FMEA for a warehouse robot in C++ (not the paper's graph), then prints its tables,
// a diagnosis and the worksheet risk ranking.
#include "fmea/semantics/inference.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/tables.hpp"

#include <iostream>

int main() {
  using namespace fmea::semantics;
  FmeaGraph g("warehouse-robot");

  auto wheel_slip = g.mode("wheel_slip", "Wheel slip");
  auto pallet_collision = g.mode("pallet_collision", "Collision with a pallet");
  auto lidar_dropout = g.mode("lidar_dropout", "Lidar drop-out");

  auto late_delivery = g.effect("late_delivery", 0.1, "Late delivery");
  auto spilled_load = g.effect("spilled_load", 0.6, "Spilled load");
  auto injury_risk = g.effect("injury_risk", 1.0, "Person at risk");

  g.cause("wet_floor", "Wet floor").leads_to(wheel_slip, 0.8).leads_to(pallet_collision, 0.2);
  g.cause("narrow_aisle", "Narrow aisle").leads_to(pallet_collision, 0.7).leads_to(wheel_slip, 0.3);
  g.cause("dusty_zone", "Dust near the dock").leads_to(lidar_dropout, 0.9).leads_to(wheel_slip, 0.1);

  wheel_slip.leads_to(late_delivery, 0.7).leads_to(spilled_load, 0.3);
  pallet_collision.leads_to(spilled_load, 0.6).leads_to(injury_risk, 0.1).leads_to(late_delivery, 0.3);
  lidar_dropout.leads_to(late_delivery, 0.5).leads_to(injury_risk, 0.2).leads_to(spilled_load, 0.3);

  try {
    g.validate();
  } catch (const GraphError& e) {
    std::cerr << e.what() << "\n";
    return 1;
  }
  const Tables t = tables_from_graph(g);
  std::cout << format_tables(t) << "\n";

  // Diagnosis: a spilled load was observed; which cause and mode explain it?
  const Vector prior = Vector::Constant(t.num_causes(), 1.0 / t.num_causes());
  const int spilled = *t.schema.effect_index("spilled_load");
  const Posterior causes = cause_given_effect(t, prior, spilled);
  const Posterior modes = mode_given_effect(t, prior, spilled);
  std::cout << "P(cause | spilled_load):\n";
  for (int c = 0; c < t.num_causes(); ++c) {
    std::cout << "  " << t.schema.cause_ids[c] << "  " << causes.posterior[c] << "\n";
  }
  std::cout << "P(mode | spilled_load):\n";
  for (int m = 0; m < t.num_modes(); ++m) {
    std::cout << "  " << t.schema.mode_ids[m] << "  " << modes.posterior[m] << "\n";
  }
  std::cout << "\nFMEA worksheet:\n" << format_ranking(t, fmea_ranking(t), 10) << "\n";
  std::cout << "As JSON:\n" << graph_to_string(g);
  return 0;
}
