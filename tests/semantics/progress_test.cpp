#include "fmea/semantics/progress.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <sstream>
#include <thread>

namespace fmea::semantics {
namespace {

using ::testing::HasSubstr;

TEST(DurationText, ReadsAsAPersonSaysIt) {
  EXPECT_EQ(duration_text(0.2), "0 s");
  EXPECT_EQ(duration_text(12.4), "12 s");
  EXPECT_EQ(duration_text(184), "3 min 4 s");
  EXPECT_EQ(duration_text(7500), "2 h 5 min");
  EXPECT_EQ(duration_text(-1), "?");
  EXPECT_EQ(duration_text(std::numeric_limits<double>::infinity()), "?");
}

TEST(ProgressLine, QuickWorkSaysNothing) {
  std::ostringstream out;
  ProgressLine line(out, "eval", "episodes", /*interval=*/60.0);
  for (int i = 1; i <= 10; ++i) line.update(i, 10);
  EXPECT_EQ(out.str(), "");
}

TEST(ProgressLine, SlowWorkReportsRateAndEtaThenItsEnd) {
  std::ostringstream out;
  // Intervals long against a busy machine's stalls, so that only the lines meant appear.
  ProgressLine line(out, "policy-headroom", "episodes", /*interval=*/0.5);
  auto report = line.callback();
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  report(3, 12);
  report(4, 12);  // within the interval of the last line: nothing
  report(12, 12);  // the end: always said once something was
  const std::string text = out.str();
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 2) << text;
  EXPECT_THAT(text, HasSubstr("[policy-headroom] 3/12 episodes (25.0%) | "));
  EXPECT_THAT(text, HasSubstr(" episodes/s | elapsed "));
  EXPECT_THAT(text, HasSubstr("[policy-headroom] 12/12 episodes (100.0%)"));
  EXPECT_THAT(text, ::testing::EndsWith(", ETA 0 s\n"));  // the end says it is the end
}

}  // namespace
}  // namespace fmea::semantics
