#include "fmea/semantics/json_io.hpp"

#include "fmea/semantics/presets.hpp"
#include "fmea/semantics/strict_json.hpp"
#include "fmea/semantics/suggest.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <sys/stat.h>
#include <cstdio>
#include <filesystem>
#include <initializer_list>
#include <string_view>
#include <vector>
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

  // `allowed` is a short list: a scan, no set built per node of a 100k-node graph.
  void check_keys(const json& obj, const std::string& where,
                  std::initializer_list<std::string_view> allowed) {
    for (auto it = obj.begin(); it != obj.end(); ++it) {
      const std::string& key = it.key();
      if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
        std::vector<std::string_view> sorted(allowed);
        std::sort(sorted.begin(), sorted.end());
        std::string list;
        for (const auto a : sorted) list.append(list.empty() ? "" : ", ").append(a);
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


// The four lists of a graph document, in the order they are read (the order of the tables).
constexpr const char* kLists[] = {"causes", "modes", "effects", "links"};
constexpr NodeKind kListKinds[] = {NodeKind::kCause, NodeKind::kMode, NodeKind::kEffect};

// Builds a graph from the parts of a document, one list element at a time, collecting every
// problem. Elements must come list by list in kLists order (causes before modes before effects
// before links); problems are reported top level first, then list by list, as they were found.
class GraphBuilder {
 public:
  // Builds into `graph` (the caller's, so that returning it copies nothing: Boost's
  // adjacency_list has no move constructor, and a moved FmeaGraph is a copied one).
  GraphBuilder(const std::string& source, FmeaGraph& graph)
      : source_(source), top_(source), lists_{Reader(source), Reader(source), Reader(source),
                                              Reader(source)}, g_(graph) {
    g_.set_source(source);
  }

  // The top-level object; the lists may be present but emptied (streamed).
  void top(const json& doc) {
    top_.check_keys(doc, "top level", {"name", "causes", "modes", "effects", "links", "normalize"});
    if (auto name = top_.get_string(doc, "name", "top level", false)) g_.set_name(*name);
    if (auto it = doc.find("normalize"); it != doc.end()) {
      if (it->is_boolean()) {
        normalize_ = it->get<bool>();
      } else {
        top_.problem("top level", "\"normalize\" must be true or false, got " + type_name(*it));
      }
    }
    for (int k = 0; k < 4; ++k) {
      auto it = doc.find(kLists[k]);
      if (it == doc.end()) {
        lists_[k].problem("top level",
                          k < 3 ? std::string("missing \"") + kLists[k] + "\" (a list of " +
                                      std::string(to_string(kListKinds[k])) + " objects)"
                                : "missing \"links\" (a list of {\"from\", \"to\", \"p\"} objects)");
      } else if (!it->is_array()) {
        lists_[k].problem("top level", std::string("\"") + kLists[k] + "\" must be a list, got " +
                                           type_name(*it));
      }
    }
  }

  void element(int list, std::size_t i, const json& e) {
    if (list < 3) {
      node(list, i, e);
    } else {
      link(i, e);
    }
  }

  // Throws GraphError with every problem found, or leaves the caller's graph validated.
  void finish() {
    std::vector<std::string> problems = top_.problems();
    for (const Reader& r : lists_) {
      problems.insert(problems.end(), r.problems().begin(), r.problems().end());
    }
    if (!problems.empty()) throw GraphError(problems);
    if (normalize_) g_.normalize_rows();
    g_.validate();
  }

 private:
  void node(int list, std::size_t i, const json& n) {
    Reader& r = lists_[list];
    const NodeKind kind = kListKinds[list];
    const std::string where = std::string(kLists[list]) + "[" + std::to_string(i) + "]";
    if (!n.is_object()) {
      r.problem(where, "must be an object, got " + type_name(n));
      return;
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
    if (!id) return;
    if (!is_valid_id(*id)) {
      r.problem(where, "id \"" + *id + "\" is not valid: expected [a-z][a-z0-9_]*");
      return;
    }
    // Ids are unique over all kinds; the graph's own index tells.
    if (g_.find(*id)) {
      r.problem(where, "duplicate id \"" + *id + "\"");
      return;
    }
    const std::string l = label.value_or("");
    switch (kind) {
      case NodeKind::kCause:
        g_.cause(*id, l);
        break;
      case NodeKind::kMode:
        g_.mode(*id, l);
        break;
      case NodeKind::kEffect:
        g_.effect(*id, severity.value_or(0.0), l);
        break;
    }
  }

  void link(std::size_t i, const json& l) {
    Reader& r = lists_[3];
    const std::string where = "links[" + std::to_string(i) + "]";
    if (!l.is_object()) {
      r.problem(where, "must be an object, got " + type_name(l));
      return;
    }
    r.check_keys(l, where, {"from", "to", "p", "detection"});
    auto from = r.get_string(l, "from", where, true);
    auto to = r.get_string(l, "to", where, true);
    auto p = r.get_number(l, "p", where);
    if (!from || !to || !p) return;
    const std::string name = where + " (" + *from + " -> " + *to + ")";
    auto f = g_.find(*from);
    auto t = g_.find(*to);
    if (!f) r.problem(name, "unknown id \"" + *from + "\"");
    if (!t) r.problem(name, "unknown id \"" + *to + "\"");
    if (!f || !t) return;
    if (g_.link_p(*f, *t)) {
      r.problem(name, "duplicate link");
      return;
    }
    g_.link(*f, *t, *p);
    if (auto d = l.find("detection"); d != l.end()) {
      const auto rating = json_int_in(*d, 1, 10);
      if (!rating) {
        r.problem(name, "\"detection\" must be an integer rating 1..10, got " + describe_json(*d));
      } else if (g_.node(*f).kind != NodeKind::kCause || g_.node(*t).kind != NodeKind::kMode) {
        r.problem(name, "\"detection\" is rated on cause -> mode links only");
      } else {
        g_.set_detection(*f, *t, static_cast<int>(*rating));
      }
    }
  }

  std::string source_;
  Reader top_;
  Reader lists_[4];
  FmeaGraph& g_;
  bool normalize_ = false;
};

// Feeds streamed list elements to a GraphBuilder in kLists order: an element of a list whose
// predecessors have not all ended yet (a file that gives "links" first) waits in a buffer.
class ListOrder {
 public:
  explicit ListOrder(GraphBuilder* builder) : builder_(builder) {}

  void element(int list, std::size_t i, json&& e) {
    if (list == next_) {
      builder_->element(list, i, e);
    } else {
      waiting_[list].emplace_back(i, std::move(e));
    }
  }
  void ended(int list) {
    ended_[list] = true;
    while (next_ < 4 && ended_[next_]) {
      ++next_;
      if (next_ < 4) flush(next_);
    }
  }
  // After the document: every list not yet read, in order.
  void finish() {
    for (; next_ < 4; ++next_) flush(next_);
  }

 private:
  void flush(int list) {
    for (const auto& [i, e] : waiting_[list]) builder_->element(list, i, e);
    waiting_[list].clear();
  }

  GraphBuilder* builder_;
  int next_ = 0;
  bool ended_[4] = {false, false, false, false};
  std::vector<std::pair<std::size_t, json>> waiting_[4];
};

int list_index(const std::string& key) {
  for (int k = 0; k < 4; ++k) {
    if (key == kLists[k]) return k;
  }
  return -1;
}

}  // namespace

FmeaGraph parse_graph(const std::string& text, const std::string& source) {
  // The four lists are streamed: a 100k-node graph never exists as a JSON tree.
  FmeaGraph graph;
  GraphBuilder builder(source, graph);
  ListOrder order(&builder);
  StreamedArrays streamed;
  streamed.keys = {"causes", "modes", "effects", "links"};
  streamed.on_element = [&](const std::string& key, std::size_t i, json&& e) {
    order.element(list_index(key), i, std::move(e));
  };
  streamed.on_array_end = [&](const std::string& key) { order.ended(list_index(key)); };
  json doc;
  try {
    doc = parse_json_strict(text, source, streamed);
  } catch (const JsonInputError& e) {
    throw GraphError({e.what()});
  }
  if (!doc.is_object()) {
    throw GraphError({source + ": top level must be an object, got " + type_name(doc)});
  }
  builder.top(doc);
  order.finish();
  builder.finish();
  return graph;
}

FmeaGraph graph_from_json(const nlohmann::json& doc, const std::string& source) {
  if (!doc.is_object()) {
    throw GraphError({source + ": top level must be an object, got " + type_name(doc)});
  }
  FmeaGraph graph;
  GraphBuilder builder(source, graph);
  builder.top(doc);
  for (int k = 0; k < 4; ++k) {
    auto it = doc.find(kLists[k]);
    if (it == doc.end() || !it->is_array()) continue;
    for (std::size_t i = 0; i < it->size(); ++i) builder.element(k, i, (*it)[i]);
  }
  builder.finish();
  return graph;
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
    const auto near = closest_name(path_or_preset, preset_names());
    throw GraphError({path_or_preset + ": no such file, and not a preset (" +
                      (near ? "did you mean '" + *near + "'? " : "") + "presets: " + names + ")"});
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
  std::vector<std::pair<Vertex, LinkProperties>> row;
  auto add_links = [&](const std::vector<Vertex>& from) {
    for (Vertex f : from) {
      row.clear();
      for (auto e : boost::make_iterator_range(boost::out_edges(f, bg))) {
        row.emplace_back(boost::target(e, bg), bg[e]);
      }
      std::sort(row.begin(), row.end(),
                [](const auto& a, const auto& b) { return a.first < b.first; });
      for (const auto& [t, link] : row) {
        json j = {{"from", graph.node(f).id}, {"to", graph.node(t).id}, {"p", link.p}};
        if (link.detection > 0) j["detection"] = link.detection;
        links.push_back(std::move(j));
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

namespace {

// Writes all of `text` to `fd` (retrying short and interrupted writes) and closes it. Returns 0,
// or the errno of the call that failed (the descriptor is closed either way).
int write_all_and_close(int fd, const std::string& text) {
  const char* p = text.data();
  std::size_t left = text.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = n < 0 ? errno : EIO;
      ::close(fd);
      return err;
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  return ::close(fd) == 0 ? 0 : errno;
}

}  // namespace

void append_to_file(const std::string& path, const std::string& text) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0666);
  if (fd < 0) {
    const int err = errno;
    throw std::runtime_error(path + ": cannot open for appending: " + std::strerror(err));
  }
  if (const int err = write_all_and_close(fd, text)) {
    throw std::runtime_error(path + ": cannot append: " + std::strerror(err));
  }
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
  if (const int err = write_all_and_close(fd, content)) {
    fail("write failed (previous content kept)", err);
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    fail("cannot rename temporary file into place", errno);
  }
}

std::string read_file(const std::string& path) { return read_input_file(path); }

}  // namespace fmea::semantics
