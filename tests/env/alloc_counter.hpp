// Counts every allocation through the global operator new of the test binary (alloc_counter.cpp
// replaces it), so a test can prove that a code path allocates nothing.
#pragma once

namespace fmea::env::testing {
long allocation_count();
}
