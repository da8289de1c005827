#include "fmea/semantics/strict_json.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iterator>
#include <memory>
#include <optional>
#include <unordered_set>
#include <vector>

namespace fmea::semantics {
namespace {

using nlohmann::json;

std::string at(const std::string& source, std::string_view text, std::size_t byte) {
  std::size_t line = 1, col = 1;
  for (std::size_t i = 0; i < byte && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      col = 1;
    } else {
      ++col;
    }
  }
  return source + ":" + std::to_string(line) + ":" + std::to_string(col);
}

// A char iterator that records how far the parser has read, so that the callback (which nlohmann
// gives no position) can name the line of a duplicate key or a too-deep bracket.
class TrackingIterator {
 public:
  using iterator_category = std::input_iterator_tag;
  using value_type = char;
  using difference_type = std::ptrdiff_t;
  using pointer = const char*;
  using reference = const char&;

  TrackingIterator() = default;
  TrackingIterator(const char* p, const char** furthest) : p_(p), furthest_(furthest) {}
  reference operator*() const { return *p_; }
  TrackingIterator& operator++() {
    ++p_;
    if (furthest_) *furthest_ = p_;
    return *this;
  }
  TrackingIterator operator++(int) {
    TrackingIterator old = *this;
    ++*this;
    return old;
  }
  bool operator==(const TrackingIterator& o) const { return p_ == o.p_; }
  bool operator!=(const TrackingIterator& o) const { return p_ != o.p_; }

 private:
  const char* p_ = nullptr;
  const char** furthest_ = nullptr;
};

std::string file_kind(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};

// Builds the document like nlohmann's own DOM parser, with the checks in front of it. (The
// parser callback interface cannot be used: it rescans the parent container at the end of each
// object, which is quadratic in a list of 100k nodes.)
class StrictHandler {
 public:
  using Dom = nlohmann::detail::json_sax_dom_parser<json>;

  StrictHandler(const std::string& source, std::string_view text, const StrictJsonLimits& limits,
                const char** furthest, const StreamedArrays* streamed = nullptr)
      : source_(source), text_(text), limits_(limits), furthest_(furthest), streamed_(streamed),
        dom_(result_, true) {}

  json take() { return std::move(result_); }

  bool null() { return scalar([&](Dom& d) { return d.null(); }, nullptr); }
  bool boolean(bool v) { return scalar([&](Dom& d) { return d.boolean(v); }, v); }
  bool number_integer(json::number_integer_t v) {
    return scalar([&](Dom& d) { return d.number_integer(v); }, v);
  }
  bool number_unsigned(json::number_unsigned_t v) {
    return scalar([&](Dom& d) { return d.number_unsigned(v); }, v);
  }
  bool number_float(json::number_float_t v, const std::string& s) {
    return scalar([&](Dom& d) { return d.number_float(v, s); }, v);
  }
  bool string(json::string_t& v) { return scalar([&](Dom& d) { return d.string(v); }, v); }
  bool binary(json::binary_t& v) { return target().binary(v); }  // not produced by JSON text

  bool start_object(std::size_t n) {
    open(true);
    return start_element().start_object(n);
  }
  bool key(json::string_t& k) {
    if (!keys_[depth_ - 1].insert(k)) {
      throw JsonInputError(here() + ": duplicate key \"" + k.substr(0, 60) +
                           (k.size() > 60 ? "..." : "") + "\" in one object");
    }
    if (depth_ == 1) top_key_ = k;
    return target().key(k);
  }
  bool end_object() {
    --depth_;
    const bool ok = target().end_object();
    finish_element();
    return ok;
  }
  bool start_array(std::size_t n) {
    const bool stream = depth_ == 1 && streamed_ != nullptr && is_streamed(top_key_);
    open(false);
    if (stream) {
      streaming_ = true;
      index_ = 0;
      return dom_.start_array(n);
    }
    return start_element().start_array(n);
  }
  bool end_array() {
    --depth_;
    if (streaming_ && depth_ == 1) {
      streaming_ = false;
      const bool ok = dom_.end_array();
      if (streamed_->on_array_end) streamed_->on_array_end(top_key_);
      return ok;
    }
    const bool ok = target().end_array();
    finish_element();
    return ok;
  }

  bool parse_error(std::size_t position, const std::string& last_token,
                   const nlohmann::detail::exception& e) {
    std::string msg = e.what();
    std::size_t where = position == 0 ? 0 : position - 1;
    // "[json.exception.parse_error.101] parse error at line 1, column 2: syntax error ..."
    if (auto pos = msg.find(": "); e.id >= 101 && e.id <= 199 && pos != std::string::npos) {
      msg = msg.substr(pos + 2);
    } else if (auto pos2 = msg.find("] "); pos2 != std::string::npos) {
      // out_of_range 406, a number too large for a double: point at the literal's start.
      msg = msg.substr(pos2 + 2);
      if (position >= last_token.size()) where = position - last_token.size();
    }
    throw JsonInputError(at(source_, text_, where) + ": malformed JSON: " + msg);
  }

 private:
  bool is_streamed(const std::string& key) const {
    for (const auto& k : streamed_->keys) {
      if (k == key) return true;
    }
    return false;
  }
  // The DOM builder that receives the next event: the current streamed element's, or the
  // document's.
  Dom& target() { return element_dom_ ? *element_dom_ : dom_; }
  // A container opening directly in a streamed array starts a new element.
  Dom& start_element() {
    if (streaming_ && depth_ == 3 && !element_dom_) {
      element_ = json();
      element_dom_.emplace(element_, true);
    }
    return target();
  }
  // A container closing back to the streamed array's level completes the element.
  void finish_element() {
    if (streaming_ && depth_ == 2 && element_dom_) {
      element_dom_.reset();
      streamed_->on_element(top_key_, index_++, std::move(element_));
      element_ = json();
    }
  }
  // A scalar directly in a streamed array is an element of its own.
  template <typename Forward, typename Value>
  bool scalar(Forward forward, Value&& value) {
    if (streaming_ && depth_ == 2 && !element_dom_) {
      streamed_->on_element(top_key_, index_++, json(std::forward<Value>(value)));
      return true;
    }
    return forward(target());
  }

  // Refuses before the container is built, so nothing deeper than the limit ever exists.
  void open(bool object) {
    if (depth_ >= limits_.max_depth) {
      throw JsonInputError(here() + ": nested deeper than " + std::to_string(limits_.max_depth) +
                           " arrays/objects");
    }
    if (keys_.size() <= depth_) keys_.resize(depth_ + 1);
    if (object) keys_[depth_].clear();
    ++depth_;
  }
  std::string here() const {
    const auto offset = static_cast<std::size_t>(*furthest_ - text_.data());
    return at(source_, text_, offset == 0 ? 0 : offset - 1);
  }

  const std::string& source_;
  std::string_view text_;
  const StrictJsonLimits& limits_;
  const char** furthest_;
  const StreamedArrays* streamed_;
  json result_;
  Dom dom_;
  std::string top_key_;              // the last key of the top-level object
  bool streaming_ = false;           // inside a streamed array (at depth 2)
  std::size_t index_ = 0;            // of the next element of that array
  json element_;                     // the element being built
  std::optional<Dom> element_dom_;   // its builder, while one is open
  std::size_t depth_ = 0;
  // The keys of one open object. Objects are mostly small: a linear scan over strings whose
  // buffers are reused from object to object allocates nothing; a big object switches to a hash.
  class KeySet {
   public:
    void clear() {
      used_ = 0;
      big_.clear();
    }
    bool insert(const std::string& k) {
      if (!big_.empty()) return big_.insert(k).second;
      for (std::size_t i = 0; i < used_; ++i) {
        if (small_[i] == k) return false;
      }
      if (used_ == kSmall) {
        big_.insert(small_.begin(), small_.end());
        return big_.insert(k).second;
      }
      if (small_.size() == used_) small_.emplace_back();
      small_[used_++] = k;
      return true;
    }

   private:
    static constexpr std::size_t kSmall = 16;
    std::vector<std::string> small_;
    std::size_t used_ = 0;
    std::unordered_set<std::string> big_;
  };
  std::vector<KeySet> keys_;  // of the open object at each depth
};

}  // namespace

json parse_json_strict(std::string_view text, const std::string& source,
                       const StrictJsonLimits& limits) {
  return parse_json_strict(text, source, StreamedArrays{}, limits);
}


json parse_json_strict(std::string_view text, const std::string& source,
                       const StreamedArrays& streamed, const StrictJsonLimits& limits) {
  if (text.size() > limits.max_bytes) {
    throw JsonInputError(source + ": " + std::to_string(text.size()) +
                         " bytes of JSON, more than the limit of " +
                         std::to_string(limits.max_bytes));
  }
  if (const auto nul = text.find('\0'); nul != std::string_view::npos) {
    throw JsonInputError(at(source, text, nul) + ": NUL byte (JSON text cannot contain one)");
  }
  const char* furthest = text.data();
  StrictHandler handler(source, text, limits, &furthest,
                        streamed.keys.empty() ? nullptr : &streamed);
  json::sax_parse(TrackingIterator(text.data(), &furthest),
                  TrackingIterator(text.data() + text.size(), nullptr), &handler);
  return handler.take();
}

void require_regular_file(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    throw JsonInputError(path + ": cannot open file (" + std::strerror(errno) + ")");
  }
  if (!S_ISREG(st.st_mode)) {
    throw JsonInputError(path + ": is " + file_kind(st.st_mode) + ", expected a regular file");
  }
}

std::string read_input_file(const std::string& path, std::size_t max_bytes) {
  // O_NONBLOCK: opening a FIFO without a writer would otherwise wait forever, before fstat could
  // tell what it is (it does nothing for a regular file's reads).
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) throw JsonInputError(path + ": cannot open file (" + std::strerror(errno) + ")");
  std::unique_ptr<std::FILE, FileCloser> file(::fdopen(fd, "rb"));
  if (!file) {
    ::close(fd);
    throw JsonInputError(path + ": cannot open file (" + std::strerror(errno) + ")");
  }
  struct stat st {};
  if (::fstat(::fileno(file.get()), &st) != 0) {
    throw JsonInputError(path + ": cannot read file (" + std::strerror(errno) + ")");
  }
  if (!S_ISREG(st.st_mode)) {
    throw JsonInputError(path + ": is " + file_kind(st.st_mode) + ", expected a regular file");
  }
  if (static_cast<std::uint64_t>(st.st_size) > max_bytes) {
    throw JsonInputError(path + ": " + std::to_string(st.st_size) + " bytes, more than the limit of " +
                         std::to_string(max_bytes) + " for this kind of file");
  }
  std::string text(static_cast<std::size_t>(st.st_size), '\0');
  const std::size_t got = std::fread(text.data(), 1, text.size(), file.get());
  if (std::ferror(file.get())) {
    throw JsonInputError(path + ": cannot read file (" + std::strerror(errno) + ")");
  }
  text.resize(got);
  // The file may have grown since fstat; refuse rather than read without bound.
  if (got == text.size() && std::fgetc(file.get()) != EOF) {
    throw JsonInputError(path + ": the file grew while it was read");
  }
  return text;
}

std::optional<std::int64_t> json_int_in(const json& value, std::int64_t min, std::int64_t max) {
  if (value.is_number_unsigned()) {
    const auto v = value.get<std::uint64_t>();
    if (max < 0 || v > static_cast<std::uint64_t>(max)) return std::nullopt;
    const auto s = static_cast<std::int64_t>(v);
    if (s < min) return std::nullopt;
    return s;
  }
  if (value.is_number_integer()) {
    const auto v = value.get<std::int64_t>();
    if (v < min || v > max) return std::nullopt;
    return v;
  }
  return std::nullopt;
}

std::optional<std::uint64_t> json_uint64(const json& value) {
  if (value.is_number_unsigned()) return value.get<std::uint64_t>();
  if (value.is_number_integer() && value.get<std::int64_t>() >= 0) {
    return static_cast<std::uint64_t>(value.get<std::int64_t>());
  }
  return std::nullopt;
}

std::string describe_json(const json& value) {
  switch (value.type()) {
    case json::value_t::object:
      return "an object with " + std::to_string(value.size()) + " key" +
             (value.size() == 1 ? "" : "s");
    case json::value_t::array:
      return "an array of " + std::to_string(value.size()) + " entr" +
             (value.size() == 1 ? "y" : "ies");
    case json::value_t::string: {
      const auto& s = value.get_ref<const std::string&>();
      // replace: a cut (or user-supplied) invalid UTF-8 sequence must not throw here.
      const auto quoted = [](const std::string& t) {
        return json(t).dump(-1, ' ', false, json::error_handler_t::replace);
      };
      if (s.size() <= 40) return quoted(s);
      return quoted(s.substr(0, 40)) + "...";
    }
    case json::value_t::discarded:
      return "nothing";
    default:
      return value.dump();  // a scalar: no recursion
  }
}

std::optional<double> parse_finite_double(std::string_view text) {
  double v = 0.0;
  const char* end = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(text.data(), end, v);
  if (text.empty() || ec != std::errc() || ptr != end || !std::isfinite(v)) return std::nullopt;
  return v;
}

}  // namespace fmea::semantics
