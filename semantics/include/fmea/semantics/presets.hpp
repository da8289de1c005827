// Presets shipped in semantics/presets/*.json and compiled into the library, loadable by name:
//   paper-true          Tables VII(b) and VIII(d): the world's real semantics
//   paper-misspecified  Tables VII(a) and VIII(c): the PM-suite prior
// Effect severities (the paper gives none): delay 0.05, coverage_loss 0.15, damage 1.0, abort 0.9.
#pragma once

#include "fmea/semantics/graph.hpp"

#include <optional>
#include <string>
#include <vector>

namespace fmea::semantics {

std::vector<std::string> preset_names();
// JSON text of a preset, or nullopt for an unknown name.
std::optional<std::string> preset_json(const std::string& name);
// Parsed graph; throws GraphError listing the known names for an unknown one.
FmeaGraph load_preset(const std::string& name);

}  // namespace fmea::semantics
