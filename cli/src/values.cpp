#include "values.hpp"

#include "commands.hpp"
#include "fmea/semantics/printable.hpp"
#include "fmea/semantics/strict_json.hpp"
#include "fmea/semantics/suggest.hpp"

#include <charconv>
#include <algorithm>
#include <filesystem>
#include <iostream>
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

namespace fs = std::filesystem;

// The same file through any spelling or link: the same inode when both exist, the same
// normalized path when one does not exist yet. Empty paths are no file.
bool same_file(const std::string& a, const std::string& b) {
  if (a.empty() || b.empty()) return false;
  std::error_code ec;
  const bool same = fs::equivalent(a, b, ec);
  if (!ec) return same;
  std::error_code ec_a, ec_b;
  const fs::path na = fs::weakly_canonical(a, ec_a), nb = fs::weakly_canonical(b, ec_b);
  return !ec_a && !ec_b && na == nb;
}

// `path` is `folder` or lies inside it (links resolved where the path exists).
bool lies_inside(const std::string& path, const std::string& folder) {
  if (path.empty() || folder.empty()) return false;
  const auto normal = [](const std::string& p) {
    std::error_code ec;
    fs::path n = fs::weakly_canonical(p, ec);
    if (ec) n = fs::absolute(p).lexically_normal();
    return n.filename().empty() ? n.parent_path() : n;  // "dir/" is "dir"
  };
  const fs::path p = normal(path), f = normal(folder);
  return std::mismatch(f.begin(), f.end(), p.begin(), p.end()).first == f.end();
}

// The "did you mean" lines of exit_on_parse_error for the words CLI11 left unparsed in `app` (""
// when none is near a known name).
std::string did_you_mean(const CLI::App& app) {
  // The command the words were given to: the last subcommand selected on the way down.
  const CLI::App* command = &app;
  for (auto chosen = command->get_subcommands(); !chosen.empty();
       chosen = command->get_subcommands()) {
    command = chosen.front();
  }
  std::vector<std::string> flags, subcommands;
  for (const CLI::Option* option : command->get_options()) {
    for (const std::string& name : option->get_lnames()) flags.push_back(name);
  }
  for (const CLI::App* sub : command->get_subcommands([](const CLI::App*) { return true; })) {
    subcommands.push_back(sub->get_name());
  }
  std::string lines;
  for (const std::string& word : app.remaining(/*recurse=*/true)) {
    const bool flag = word.rfind("--", 0) == 0;
    const std::string name = flag ? word.substr(2, word.find('=') - 2) : word;
    if (const auto best = semantics::closest_name(name, flag ? flags : subcommands)) {
      const std::string dashes = flag ? "--" : "";
      lines += "\n" + dashes + name + ": did you mean '" + dashes + *best + "'?";
    }
  }
  return lines;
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

void refuse_outputs_over_inputs(const std::vector<PathArg>& outputs,
                                const std::vector<PathArg>& inputs) {
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    const PathArg& out = outputs[i];
    for (const PathArg& in : inputs) {
      if (same_file(out.path, in.path)) {
        throw CliError(out.flag + " '" + out.path + "' is the same file as " + in.flag + " '" +
                       in.path + "'; refusing to overwrite an input");
      }
      if (in.folder && lies_inside(out.path, in.path)) {
        throw CliError(out.flag + " '" + out.path + "' lies inside " + in.flag + " '" +
                       in.path + "'; refusing to write into an input folder");
      }
      if (out.folder && lies_inside(in.path, out.path)) {
        throw CliError(in.flag + " '" + in.path + "' lies inside " + out.flag + " '" + out.path +
                       "', which this command writes; refusing to overwrite an input");
      }
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (same_file(out.path, outputs[j].path)) {
        throw CliError(out.flag + " '" + out.path + "' is the same file as " + outputs[j].flag +
                       " '" + outputs[j].path + "'; each output needs its own file");
      }
    }
  }
}

int exit_on_parse_error(CLI::App& app, const CLI::ParseError& e) {
  if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) return app.exit(e);
  // Words left unparsed (a mistyped flag: "not expected"; a mistyped command: "A subcommand is
  // required") get the nearest known name.
  const std::string hints = did_you_mean(app);
  std::cerr << semantics::printable(e.what() + hints)
            << "\nRun with --help for more information.\n";
  return e.get_exit_code();
}

int exit_on_error(const std::exception& e) {
  std::cerr << "fmeanet: error: " << semantics::printable(e.what()) << "\n";
  return 1;
}

void refuse_non_regular_output(const std::string& path, const std::string& flag) {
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
