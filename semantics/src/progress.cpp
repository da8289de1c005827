#include "fmea/semantics/progress.hpp"

#include <cmath>
#include <iomanip>
#include <sstream>

namespace fmea::semantics {

std::string duration_text(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  std::ostringstream o;
  const long s = static_cast<long>(seconds + 0.5);
  if (s >= 3600) {
    o << s / 3600 << " h " << (s % 3600) / 60 << " min";
  } else if (s >= 60) {
    o << s / 60 << " min " << s % 60 << " s";
  } else {
    o << s << " s";
  }
  return o.str();
}

ProgressLine::ProgressLine(std::ostream& out, std::string what, std::string unit, double interval)
    : out_(out),
      what_(std::move(what)),
      unit_(std::move(unit)),
      interval_(interval),
      start_(std::chrono::steady_clock::now()),
      last_(start_) {}

void ProgressLine::update(long long done, long long total) {
  const auto now = std::chrono::steady_clock::now();
  const bool last = done >= total;
  // Work done within the first interval says nothing at all; then a line every interval and one
  // for the last unit.
  if (!reported_ && std::chrono::duration<double>(now - start_).count() < interval_) return;
  if (!last && std::chrono::duration<double>(now - last_).count() < interval_) return;
  reported_ = true;
  last_ = now;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double rate = elapsed > 0 ? static_cast<double>(done) / elapsed : 0.0;
  std::ostringstream o;
  o << "[" << what_ << "] " << done << "/" << total << " " << unit_ << " (" << std::fixed
    << std::setprecision(1) << (total > 0 ? 100.0 * static_cast<double>(done) / total : 100.0)
    << "%) | " << std::setprecision(rate >= 10 ? 0 : 2) << rate << " " << unit_
    << "/s | elapsed " << duration_text(elapsed) << ", ETA "
    << (last ? "0 s" : duration_text(rate > 0 ? (total - done) / rate : -1.0)) << "\n";
  out_ << o.str() << std::flush;
}

ProgressCallback ProgressLine::callback() {
  return [this](long long done, long long total) { update(done, total); };
}

}  // namespace fmea::semantics
