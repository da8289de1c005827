#include "fmea/semantics/suggest.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace fmea::semantics {
namespace {

TEST(Suggest, EditDistanceCountsInsertionsDeletionsAndSubstitutions) {
  EXPECT_EQ(edit_distance("", ""), 0u);
  EXPECT_EQ(edit_distance("beta", "beta"), 0u);
  EXPECT_EQ(edit_distance("betta", "beta"), 1u);     // one deletion
  EXPECT_EQ(edit_distance("bta", "beta"), 1u);       // one insertion
  EXPECT_EQ(edit_distance("bexa", "beta"), 1u);      // one substitution
  EXPECT_EQ(edit_distance("kitten", "sitting"), 3u);
  EXPECT_EQ(edit_distance("", "abc"), 3u);
  EXPECT_EQ(edit_distance("abc", ""), 3u);
  EXPECT_EQ(edit_distance("ab", "ba"), 1u);          // a swap of neighbours is one edit
  EXPECT_EQ(edit_distance("trian", "train"), 1u);
  EXPECT_EQ(edit_distance("ca", "abc"), 3u);          // optimal string alignment, not Damerau's 2
}

TEST(Suggest, ClosestNameIsTheNearestWhenNearEnough) {
  // Flags as the command line passes them: without their "--".
  const std::vector<std::string> flags{"n", "out", "truth", "seed", "accuracy"};
  EXPECT_EQ(closest_name("num", flags), "n");  // the issue's `simulate-events --num 100`
  EXPECT_EQ(closest_name("seeds", flags), "seed");
  EXPECT_EQ(closest_name("accuracyy", flags), "accuracy");
  EXPECT_EQ(closest_name("acuracy", flags), "accuracy");
  EXPECT_EQ(closest_name("gamm", {"gamma", "beta"}), "gamma");
  // Too far from everything, or too short to tell: nothing rather than a wild guess.
  EXPECT_EQ(closest_name("bogus", flags), std::nullopt);   // 3 from "out", "n" is no prefix
  EXPECT_EQ(closest_name("noise", flags), std::nullopt);   // "n" is a prefix, 4 edits away
  EXPECT_EQ(closest_name("truht", flags), "truth");        // one swap
  EXPECT_EQ(closest_name("trian", {"train", "eval"}), "train");
  EXPECT_EQ(closest_name("x", {"y"}), "y");                // 1 edit is always near enough
  EXPECT_EQ(closest_name("xy", {"ab"}), std::nullopt);
  EXPECT_EQ(closest_name("steps", {}), std::nullopt);
  // A name that is known was not mistyped.
  EXPECT_EQ(closest_name("out", flags), std::nullopt);
  // Equally near: the first listed.
  EXPECT_EQ(closest_name("cat", {"bat", "hat", "cut"}), "bat");
}

}  // namespace
}  // namespace fmea::semantics
