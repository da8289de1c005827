#include "values.hpp"

#include "commands.hpp"
#include "fmea/semantics/strict_json.hpp"

#include <charconv>
#include <algorithm>
#include <filesystem>
#include <system_error>

namespace fmea::cli {
namespace {

bool all_digits(const std::string& s, std::size_t from) {
  if (s.size() <= from) return false;
  for (std::size_t i = from; i < s.size(); ++i) {
    if (s[i] < '0' || s[i] > '9') return false;
  }
  return true;
}

}  // namespace

CLI::Validator finite_number() {
  return CLI::Validator(
      [](std::string& value) -> std::string {
        if (semantics::parse_finite_double(value)) return "";
        return "expected a finite number, got '" + value + "'";
      },
      "NUMBER");
}

CLI::Validator integer_in(std::int64_t min, std::int64_t max) {
  return CLI::Validator(
      [min, max](std::string& value) -> std::string {
        const std::string range = " in [" + std::to_string(min) + ", " + std::to_string(max) + "]";
        std::int64_t v = 0;
        const char* end = value.data() + value.size();
        const bool shape = all_digits(value, value.rfind('-', 0) == 0 ? 1 : 0);
        auto [ptr, ec] = std::from_chars(value.data(), end, v);
        if (!shape || ec != std::errc() || ptr != end || v < min || v > max) {
          return "expected an integer" + range + ", got '" + value + "'";
        }
        return "";
      },
      "INT");
}

CLI::Validator unsigned_in(std::uint64_t min, std::uint64_t max) {
  return CLI::Validator(
      [min, max](std::string& value) -> std::string {
        const std::string range = " in [" + std::to_string(min) + ", " + std::to_string(max) + "]";
        std::uint64_t v = 0;
        const char* end = value.data() + value.size();
        auto [ptr, ec] = std::from_chars(value.data(), end, v);
        if (!all_digits(value, 0) || ec != std::errc() || ptr != end || v < min || v > max) {
          return "expected an integer" + range + ", got '" + value + "'";
        }
        return "";
      },
      "UINT");
}

void refuse_same_file(const std::string& out, const std::string& out_flag, const std::string& in,
                      const std::string& in_flag) {
  namespace fs = std::filesystem;
  if (out.empty() || in.empty()) return;
  std::error_code ec;
  bool same = fs::equivalent(out, in, ec);  // both exist: same inode
  if (ec) {
    // One does not exist yet: compare the normalized paths.
    std::error_code ec_out, ec_in;
    const fs::path a = fs::weakly_canonical(out, ec_out), b = fs::weakly_canonical(in, ec_in);
    same = !ec_out && !ec_in && a == b;
  }
  if (same) {
    throw CliError(out_flag + " '" + out + "' is the same file as " + in_flag + " '" + in +
                   "'; refusing to overwrite an input");
  }
}

void refuse_output_inside(const std::string& out, const std::string& out_flag,
                          const std::string& folder, const std::string& folder_flag) {
  namespace fs = std::filesystem;
  if (out.empty() || folder.empty()) return;
  const auto normal = [](const std::string& p) {
    std::error_code ec;
    fs::path n = fs::weakly_canonical(p, ec);
    if (ec) n = fs::absolute(p).lexically_normal();
    return n.filename().empty() ? n.parent_path() : n;  // "dir/" is "dir"
  };
  const fs::path o = normal(out), f = normal(folder);
  if (std::mismatch(f.begin(), f.end(), o.begin(), o.end()).first == f.end()) {
    throw CliError(out_flag + " '" + out + "' lies inside " + folder_flag + " '" + folder +
                   "'; refusing to write into an input folder");
  }
}

void refuse_non_regular_output(const std::string& path, const std::string& flag) {
  namespace fs = std::filesystem;
  if (path.empty()) return;
  std::error_code ec;
  const auto status = fs::status(path, ec);
  if (!ec && fs::exists(status) && !fs::is_regular_file(status)) {
    throw CliError(flag + " '" + path + "' is " +
                   (fs::is_directory(status) ? "a directory" : "not a regular file") +
                   "; expected a file to write");
  }
}

}  // namespace fmea::cli
