#include "fmea/semantics/json_io.hpp"

#include "fmea/semantics/presets.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <unistd.h>

namespace fmea::semantics {
namespace {

using nlohmann::json;

// Line and column (1-based) of a byte offset in text.
std::pair<std::size_t, std::size_t> line_column(const std::string& text, std::size_t byte) {
  std::size_t line = 1, col = 1;
  for (std::size_t i = 0; i < byte && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      col = 1;
    } else {
      ++col;
    }
  }
  return {line, col};
}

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
    doc = json::parse(text);
  } catch (const json::parse_error& e) {
    const auto [line, col] = line_column(text, e.byte == 0 ? 0 : e.byte - 1);
    std::string msg = e.what();
    if (auto pos = msg.find(": "); pos != std::string::npos) msg = msg.substr(pos + 2);
    throw GraphError({source + ":" + std::to_string(line) + ":" + std::to_string(col) +
                      ": malformed JSON: " + msg});
  } catch (const json::exception& e) {
    // A number too large for a double ("1e400") is an out_of_range error without a position;
    // locate the literal it quotes.
    std::string msg = e.what();
    if (auto pos = msg.find("] "); pos != std::string::npos) msg = msg.substr(pos + 2);
    std::string where = source;
    const auto open = msg.find('\''), close = msg.rfind('\'');
    if (open != std::string::npos && close > open) {
      if (auto at = text.find(msg.substr(open + 1, close - open - 1)); at != std::string::npos) {
        const auto [line, col] = line_column(text, at);
        where += ":" + std::to_string(line) + ":" + std::to_string(col);
      }
    }
    throw GraphError({where + ": malformed JSON: " + msg});
  }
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
    text = read_file(path);
  } catch (const std::runtime_error& e) {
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
  auto add_links = [&](const std::vector<Vertex>& from, const std::vector<Vertex>& to) {
    for (Vertex f : from) {
      for (Vertex t : to) {
        if (auto p = graph.link_p(f, t)) {
          links.push_back({{"from", graph.node(f).id}, {"to", graph.node(t).id}, {"p", *p}});
        }
      }
    }
  };
  add_links(graph.causes(), graph.modes());
  add_links(graph.modes(), graph.effects());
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
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::error_code ec;
  if (!dir.empty()) fs::create_directories(dir, ec);
  std::string tmp_name = ".";
  tmp_name.append(target.filename().string()).append(".tmp.").append(std::to_string(::getpid()));
  const fs::path tmp = dir / tmp_name;
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(path + ": cannot write (temporary file " + tmp.string() + ")");
    out.write(content.data(), static_cast<std::streamsize>(content.size()));
    out.flush();
    if (!out) {
      out.close();
      fs::remove(tmp, ec);
      throw std::runtime_error(path + ": write failed");
    }
  }
  fs::rename(tmp, target, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw std::runtime_error(path + ": cannot rename temporary file into place: " + ec.message());
  }
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open file");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace fmea::semantics
