#include "fmea/semantics/json_io.hpp"

#include "fmea/semantics/presets.hpp"
#include "fmea/semantics/strict_json.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <sys/stat.h>
#include <cstdio>
#include <filesystem>
#include <set>
#include <unistd.h>

namespace fmea::semantics {
namespace {

using nlohmann::json;

std::string type_name(const json& j) { return j.type_name(); }

class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  void problem(const std::string& where, const std::string& what) {
    problems_.push_back(source_ + ": " + where + ": " + what);
  }
  bool ok() const { return problems_.empty(); }
  const std::vector<std::string>& problems() const { return problems_; }

  void check_keys(const json& obj, const std::string& where, const std::set<std::string>& allowed) {
    for (const auto& [key, value] : obj.items()) {
      if (!allowed.count(key)) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        problem(where, "unknown key \"" + key + "\" (expected one of: " + list + ")");
      }
    }
  }

  std::optional<std::string> get_string(const json& obj, const std::string& key,
                                        const std::string& where, bool required) {
    auto it = obj.find(key);
    if (it == obj.end()) {
      if (required) problem(where, "missing \"" + key + "\"");
      return std::nullopt;
    }
    if (!it->is_string()) {
      problem(where, "\"" + key + "\" must be a string, got " + type_name(*it));
      return std::nullopt;
    }
    return it->get<std::string>();
  }

  std::optional<double> get_number(const json& obj, const std::string& key,
                                   const std::string& where) {
    auto it = obj.find(key);
    if (it == obj.end()) {
      problem(where, "missing \"" + key + "\"");
      return std::nullopt;
    }
    if (!it->is_number()) {
      problem(where, "\"" + key + "\" must be a number, got " + type_name(*it));
      return std::nullopt;
    }
    return it->get<double>();
  }

 private:
  std::string source_;
  std::vector<std::string> problems_;
};

}  // namespace

FmeaGraph parse_graph(const std::string& text, const std::string& source) {
  json doc;
  try {
    doc = parse_json_strict(text, source);
  } catch (const JsonInputError& e) {
    throw GraphError({e.what()});
  }
  return graph_from_json(doc, source);
}

FmeaGraph graph_from_json(const nlohmann::json& doc, const std::string& source) {
  Reader r(source);
  if (!doc.is_object()) {
    throw GraphError({source + ": top level must be an object, got " + type_name(doc)});
  }
  r.check_keys(doc, "top level", {"name", "causes", "modes", "effects", "links", "normalize"});

  FmeaGraph g;
  g.set_source(source);
  if (auto name = r.get_string(doc, "name", "top level", false)) g.set_name(*name);
  bool normalize = false;
  if (auto it = doc.find("normalize"); it != doc.end()) {
    if (it->is_boolean()) {
      normalize = it->get<bool>();
    } else {
      r.problem("top level", "\"normalize\" must be true or false, got " + type_name(*it));
    }
  }

  std::set<std::string> seen;
  auto read_nodes = [&](const char* key, NodeKind kind) {
    auto it = doc.find(key);
    if (it == doc.end()) {
      r.problem("top level", std::string("missing \"") + key + "\" (a list of " +
                                 std::string(to_string(kind)) + " objects)");
      return;
    }
    if (!it->is_array()) {
      r.problem("top level", std::string("\"") + key + "\" must be a list, got " + type_name(*it));
      return;
    }
    for (std::size_t i = 0; i < it->size(); ++i) {
      const json& n = (*it)[i];
      const std::string where = std::string(key) + "[" + std::to_string(i) + "]";
      if (!n.is_object()) {
        r.problem(where, "must be an object, got " + type_name(n));
        continue;
      }
      if (kind == NodeKind::kEffect) {
        r.check_keys(n, where, {"id", "label", "severity"});
      } else {
        r.check_keys(n, where, {"id", "label"});
      }
      auto id = r.get_string(n, "id", where, true);
      auto label = r.get_string(n, "label", where, false);
      std::optional<double> severity;
      if (kind == NodeKind::kEffect) severity = r.get_number(n, "severity", where);
      if (!id) continue;
      if (!is_valid_id(*id)) {
        r.problem(where, "id \"" + *id + "\" is not valid: expected [a-z][a-z0-9_]*");
        continue;
      }
      if (!seen.insert(*id).second) {
        r.problem(where, "duplicate id \"" + *id + "\"");
        continue;
      }
      const std::string l = label.value_or("");
      switch (kind) {
        case NodeKind::kCause:
          g.cause(*id, l);
          break;
        case NodeKind::kMode:
          g.mode(*id, l);
          break;
        case NodeKind::kEffect:
          g.effect(*id, severity.value_or(0.0), l);
          break;
      }
    }
  };
  read_nodes("causes", NodeKind::kCause);
  read_nodes("modes", NodeKind::kMode);
  read_nodes("effects", NodeKind::kEffect);

  if (auto it = doc.find("links"); it == doc.end()) {
    r.problem("top level", "missing \"links\" (a list of {\"from\", \"to\", \"p\"} objects)");
  } else if (!it->is_array()) {
    r.problem("top level", "\"links\" must be a list, got " + type_name(*it));
  } else {
    for (std::size_t i = 0; i < it->size(); ++i) {
      const json& l = (*it)[i];
      const std::string where = "links[" + std::to_string(i) + "]";
      if (!l.is_object()) {
        r.problem(where, "must be an object, got " + type_name(l));
        continue;
      }
      r.check_keys(l, where, {"from", "to", "p"});
      auto from = r.get_string(l, "from", where, true);
      auto to = r.get_string(l, "to", where, true);
      auto p = r.get_number(l, "p", where);
      if (!from || !to || !p) continue;
      const std::string name = where + " (" + *from + " -> " + *to + ")";
      auto f = g.find(*from);
      auto t = g.find(*to);
      if (!f) r.problem(name, "unknown id \"" + *from + "\"");
      if (!t) r.problem(name, "unknown id \"" + *to + "\"");
      if (!f || !t) continue;
      if (g.link_p(*f, *t)) {
        r.problem(name, "duplicate link");
        continue;
      }
      g.link(*f, *t, *p);
    }
  }
  if (!r.ok()) throw GraphError(r.problems());
  if (normalize) g.normalize_rows();
  g.validate();
  return g;
}

FmeaGraph load_graph(const std::string& path) {
  std::string text;
  try {
    text = read_input_file(path, kMaxGraphFileBytes);
  } catch (const JsonInputError& e) {
    throw GraphError({e.what()});
  }
  return parse_graph(text, path);
}

FmeaGraph load_graph_or_preset(const std::string& path_or_preset) {
  if (!std::filesystem::exists(path_or_preset)) {
    if (auto text = preset_json(path_or_preset)) {
      return parse_graph(*text, "preset " + path_or_preset);
    }
    std::string names;
    for (const auto& n : preset_names()) names += (names.empty() ? "" : ", ") + n;
    throw GraphError({path_or_preset + ": no such file, and not a preset (presets: " + names +
                      ")"});
  }
  return load_graph(path_or_preset);
}

nlohmann::json graph_to_json(const FmeaGraph& graph) {
  json doc = json::object();
  doc["name"] = graph.name();
  auto nodes = [&](const std::vector<Vertex>& vs, bool effect) {
    json arr = json::array();
    for (Vertex v : vs) {
      const auto& p = graph.node(v);
      json n = {{"id", p.id}};
      if (!p.label.empty()) n["label"] = p.label;
      if (effect) n["severity"] = p.severity;
      arr.push_back(std::move(n));
    }
    return arr;
  };
  doc["causes"] = nodes(graph.causes(), false);
  doc["modes"] = nodes(graph.modes(), false);
  doc["effects"] = nodes(graph.effects(), true);
  json links = json::array();
  // Out-edges of each node sorted by target: vertices are numbered in declaration order, so this
  // is the column order of the tables, in time linear in the links (not |C| x |M|).
  const BoostGraph& bg = graph.boost_graph();
  std::vector<std::pair<Vertex, double>> row;
  auto add_links = [&](const std::vector<Vertex>& from) {
    for (Vertex f : from) {
      row.clear();
      for (auto e : boost::make_iterator_range(boost::out_edges(f, bg))) {
        row.emplace_back(boost::target(e, bg), bg[e].p);
      }
      std::sort(row.begin(), row.end());
      for (const auto& [t, p] : row) {
        links.push_back({{"from", graph.node(f).id}, {"to", graph.node(t).id}, {"p", p}});
      }
    }
  };
  add_links(graph.causes());
  add_links(graph.modes());
  doc["links"] = std::move(links);
  doc["normalize"] = false;
  return doc;
}

std::string graph_to_string(const FmeaGraph& graph) { return graph_to_json(graph).dump(2) + "\n"; }

void save_graph(const FmeaGraph& graph, const std::string& path) {
  write_file_atomic(path, graph_to_string(graph));
}

void write_file_atomic(const std::string& path, const std::string& content) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  if (path.empty() || !target.has_filename()) {
    throw std::runtime_error("'" + path + "': expected a file name, not a folder");
  }
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::error_code ec;
  if (!dir.empty()) fs::create_directories(dir, ec);
  // Replacing keeps the old file's permissions; a folder, device or FIFO is never replaced.
  struct stat old {};
  const bool replacing = ::stat(path.c_str(), &old) == 0;
  if (replacing && !S_ISREG(old.st_mode)) {
    throw std::runtime_error(path + ": " +
                             (S_ISDIR(old.st_mode) ? "is a directory" : "is not a regular file") +
                             "; refusing to replace it");
  }
  std::string tmp_name = ".";
  tmp_name.append(target.filename().string()).append(".tmp.").append(std::to_string(::getpid()));
  const std::string tmp = (dir / tmp_name).string();
  const auto fail = [&](const std::string& what, int err) {
    ::unlink(tmp.c_str());
    throw std::runtime_error(path + ": " + what + ": " + std::strerror(err));
  };
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd < 0) {
    const int err = errno;
    throw std::runtime_error(path + ": cannot create temporary file " + tmp + ": " +
                             std::strerror(err));
  }
  if (replacing && ::fchmod(fd, old.st_mode & 07777) != 0) {
    const int err = errno;
    ::close(fd);
    fail("cannot keep the permissions of the file being replaced", err);
  }
  const char* p = content.data();
  std::size_t left = content.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = n < 0 ? errno : EIO;
      ::close(fd);
      fail("write failed (previous content kept)", err);
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  if (::close(fd) != 0) fail("write failed (previous content kept)", errno);
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    fail("cannot rename temporary file into place", errno);
  }
}

std::string read_file(const std::string& path) { return read_input_file(path); }

}  // namespace fmea::semantics
