#include "fmea/semantics/graph.hpp"
#include <gtest/gtest.h>
TEST(Graph, Placeholder) { EXPECT_TRUE(fmea::semantics::is_valid_id("a")); }
