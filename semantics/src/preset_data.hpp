#pragma once

#include <string>
#include <utility>
#include <vector>

namespace fmea::semantics::internal {

// (name, JSON text) of every preset compiled into the library.
const std::vector<std::pair<std::string, std::string>>& preset_table();
// JSON text of semantics/scales/default.json (the default worksheet rating scales).
const std::string& default_scales_json();

}  // namespace fmea::semantics::internal
