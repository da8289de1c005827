// "Did you mean ...?" for a name the user mistyped: a config key (`--set betta=0.1`), a command
// line flag (`--num`), a subcommand. One rule everywhere: the known name nearest by edit distance
// (insertions, deletions, substitutions and swaps of two neighbouring bytes, one edit each), if
// it is near enough to be what was meant.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace fmea::semantics {

// The optimal string alignment distance between two byte strings: Levenshtein's with a swap of
// two neighbouring bytes as one edit ("trian" is 1 from "train"), no substring edited twice.
std::size_t edit_distance(std::string_view a, std::string_view b);

// The name of `names` nearest to `word` (the first of equally near ones) if it is near enough: a
// distance of at most 3 that is at most a third of `word`'s length (at least 1), or one of the two
// a prefix of the other ("num" for "n", "seed" for "seeds"). Nothing for an exact match (nothing
// was mistyped), an empty list or a word far from every name ("bogus" is 3 from "out": nothing).
// Callers strip what all names share, such as a flag's "--".
std::optional<std::string> closest_name(std::string_view word,
                                        const std::vector<std::string>& names);

}  // namespace fmea::semantics
