// What a long run tells the person waiting for it: how far it is, how fast it goes, how long it
// has left. One wording for every command (train, reproduce's jobs, the measurements that play
// hundreds of episodes).
#pragma once

#include <chrono>
#include <functional>
#include <ostream>
#include <string>

namespace fmea::semantics {

// "2 h 5 min", "3 min 4 s", "12 s"; "?" for a negative or non-finite time.
std::string duration_text(double seconds);

// Progress of work counted in units, reported by the work as it goes: `done` of `total` finished.
using ProgressCallback = std::function<void(long long done, long long total)>;

// A progress line for counted work, written to `out` (one line per report):
//   [policy-headroom] 37/200 episodes (18.5%) | 2.1 episodes/s | elapsed 18 s, ETA 1 min 17 s
// nothing for work done within the first `interval` seconds; then at most one line every
// `interval` seconds and one when the last unit is done. The rate is over the whole run so far
// (units per second of wall time since the line was made).
class ProgressLine {
 public:
  ProgressLine(std::ostream& out, std::string what, std::string unit, double interval = 2.0);
  void update(long long done, long long total);
  // A ProgressCallback that updates this line (which must outlive it).
  ProgressCallback callback();

 private:
  std::ostream& out_;
  std::string what_, unit_;
  double interval_;
  std::chrono::steady_clock::time_point start_, last_;
  bool reported_ = false;
};

}  // namespace fmea::semantics
