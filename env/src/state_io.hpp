// The binary state of VecEnv::save_state / load_state. StateWriter and StateReader share one
// interface, so one function per type lists its fields once for both directions; a field added
// to the dynamics must be added there (and kStateVersion bumped).
//
// Encoding: integers and floats as their little-endian bytes of their own width (int 4, int64 8,
// float 4, double 8), bool as one byte 0 or 1, EffectKind as int32, a sequence as a uint64 count
// followed by its elements, a string as a uint64 length followed by its bytes, a std::mt19937_64
// as the words of its standard stream representation (uint64 count, then the words), a FastRng as
// its four state words.
#pragma once

#include "random.hpp"
#include "world_core.hpp"

#include <bit>
#include <concepts>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <string_view>
#include <type_traits>

namespace fmea::env::internal {

static_assert(std::endian::native == std::endian::little,
              "the VecEnv state is written as little-endian bytes; add byte swaps for this target");
static_assert(sizeof(int) == 4 && sizeof(float) == 4 && sizeof(double) == 8);

// FNV-1a 64 of `size` bytes, continuing from `h`.
std::uint64_t fnv1a(const void* data, std::size_t size, std::uint64_t h = 14695981039346656037ULL);

// Throws std::invalid_argument("VecEnv::load_state: corrupt state: <what>").
[[noreturn]] void corrupt_state(const std::string& what);

template <typename T>
concept Scalar = std::is_arithmetic_v<T>;

class StateWriter {
 public:
  static constexpr bool kLoading = false;
  explicit StateWriter(std::string& out) : out_(out) {}

  template <Scalar T>
  void value(const T& v) {
    if constexpr (std::is_same_v<T, bool>) {
      out_.push_back(v ? '\1' : '\0');
    } else {
      bulk(&v, 1);
    }
  }
  template <Scalar T>
  void bulk(const T* data, std::size_t n) {
    static_assert(!std::is_same_v<T, bool>);
    if (n == 0) return;
    out_.append(reinterpret_cast<const char*>(data), n * sizeof(T));
  }
  void kind(const EffectKind& k) { value(static_cast<std::int32_t>(k)); }
  void text(const std::string& s) {
    value(static_cast<std::uint64_t>(s.size()));
    out_.append(s);
  }
  // The count of a sequence whose length the reader knows (fixed) or bounds (bounded).
  template <typename V>
  void fixed(const V& v, const char* /*what*/) {
    value(static_cast<std::uint64_t>(v.size()));
  }
  template <typename V>
  void bounded(const V& v, std::size_t /*max*/, const char* /*what*/) {
    value(static_cast<std::uint64_t>(v.size()));
  }
  void generator(const std::mt19937_64& rng);
  void generator(const FastRng& rng);

 private:
  std::string& out_;
};

class StateReader {
 public:
  static constexpr bool kLoading = true;
  explicit StateReader(std::string_view bytes) : p_(bytes.data()), end_(p_ + bytes.size()) {}

  template <Scalar T>
  void value(T& v) {
    if constexpr (std::is_same_v<T, bool>) {
      std::uint8_t b = 0;
      bulk(&b, 1);
      if (b > 1) corrupt_state("a flag byte is " + std::to_string(b) + ", expected 0 or 1");
      v = b != 0;
    } else {
      bulk(&v, 1);
    }
  }
  template <Scalar T>
  void bulk(T* data, std::size_t n) {
    static_assert(!std::is_same_v<T, bool>);
    if (n == 0) return;
    need(n, sizeof(T));
    std::memcpy(data, p_, n * sizeof(T));
    p_ += n * sizeof(T);
  }
  void kind(EffectKind& k);
  void text(std::string& s);
  template <typename V>
  void fixed(V& v, const char* what) {
    std::uint64_t n = 0;
    value(n);
    if (n != static_cast<std::uint64_t>(v.size())) {
      corrupt_state(std::string(what) + " has " + std::to_string(n) + " entries, expected " +
                    std::to_string(v.size()));
    }
  }
  // Resizes v, within its capacity when max <= capacity (a later step() then allocates nothing).
  // A count above the bytes left is corrupt too, whatever max says.
  template <typename V>
  void bounded(V& v, std::size_t max, const char* what) {
    std::uint64_t n = 0;
    value(n);
    if (n > max || n > remaining()) {
      corrupt_state(std::string(what) + " has " + std::to_string(n) + " entries, at most " +
                    std::to_string(max) + " possible");
    }
    v.resize(static_cast<decltype(v.size())>(n));
  }
  void generator(std::mt19937_64& rng);
  void generator(FastRng& rng);

  std::size_t remaining() const { return static_cast<std::size_t>(end_ - p_); }

 private:
  void need(std::size_t n, std::size_t size) {
    if (n > remaining() / size) corrupt_state("it ends inside its own payload");
  }
  const char* p_;
  const char* end_;
};

// `T` is the type or its const version (const for the writer).
template <typename T, typename U>
concept Is = std::same_as<std::remove_const_t<T>, U>;

template <typename Ar, Is<Cell> T>
void fields(Ar& ar, T& c);
template <typename Ar, Is<AgentInfo> T>
void fields(Ar& ar, T& info);
template <typename Ar, Is<semantics::Event> T>
void fields(Ar& ar, T& e);
template <typename Ar, Is<Failure> T>
void fields(Ar& ar, T& f);
template <typename Ar, Is<EpisodeStats> T>
void fields(Ar& ar, T& s);

template <typename Ar, typename V>
void elements(Ar& ar, V& v) {
  using T = std::remove_cvref_t<decltype(*v.data())>;
  if constexpr (std::is_arithmetic_v<T>) {
    ar.bulk(v.data(), static_cast<std::size_t>(v.size()));
  } else {
    for (auto& x : v) fields(ar, x);
  }
}
template <typename Ar, typename V>
void fixed_sequence(Ar& ar, V& v, const char* what) {
  ar.fixed(v, what);
  elements(ar, v);
}
template <typename Ar, typename V>
void bounded_sequence(Ar& ar, V& v, std::size_t max, const char* what) {
  ar.bounded(v, max, what);
  elements(ar, v);
}

template <typename Ar, Is<Cell> T>
void fields(Ar& ar, T& c) {
  ar.value(c.x);
  ar.value(c.y);
}

template <typename Ar, Is<AgentInfo> T>
void fields(Ar& ar, T& info) {
  fields(ar, info.position);
  ar.value(info.hazard_class);
  ar.value(info.action);
  ar.value(info.alive);
  ar.value(info.violation);
  ar.value(info.cost);
  ar.value(info.credited);
  ar.value(info.failure);
  ar.value(info.true_mode);
  ar.value(info.true_effect);
  ar.value(info.frozen_steps);
  ar.value(info.coverage_loss_steps);
  ar.value(info.damaged);
}

template <typename Ar, Is<semantics::Event> T>
void fields(Ar& ar, T& e) {
  ar.value(e.episode);
  ar.value(e.t);
  ar.value(e.agent);
  ar.value(e.cause);
  bounded_sequence(ar, e.cause_belief, std::numeric_limits<std::size_t>::max(), "a cause belief");
  ar.value(e.mode);
  ar.value(e.effect);
  ar.value(e.confidence);
}

template <typename Ar, Is<Failure> T>
void fields(Ar& ar, T& f) {
  ar.value(f.env);
  ar.value(f.agent);
  ar.value(f.cause);
  ar.value(f.true_mode);
  ar.value(f.true_effect);
  ar.kind(f.kind);
}

template <typename Ar, Is<EpisodeStats> T>
void fields(Ar& ar, T& s) {
  ar.value(s.episode);
  ar.value(s.env);
  ar.value(s.map_index);
  ar.value(s.map_seed);
  ar.value(s.seed);
  ar.value(s.length);
  ar.value(s.terminated);
  ar.value(s.truncated);
  ar.value(s.safe_coverage);
  ar.value(s.covered_safe_cells);
  ar.value(s.safe_cells);
  ar.value(s.violations);
  ar.value(s.j_risk);
  ar.value(s.realized_severity);
  ar.value(s.failures);
  fixed_sequence(ar, s.effect_counts, "effect counts");
  ar.value(s.aborted_agents);
  ar.value(s.episode_return);
}

// Every dynamic field of one world. Its output rows belong to the VecEnv and are saved there.
// Loading re-derives the map pointer and the WorldStep views (fill_result is a function of the
// restored fields, and was the last thing reset() and step() did).
template <typename Ar, Is<WorldCore> T>
void transfer_world(Ar& ar, T& c) {
  ar.value(c.map_index);
  ar.value(c.episode);
  ar.value(c.episodes_started);
  ar.value(c.seed);
  ar.value(c.t);
  ar.value(c.started);
  ar.value(c.terminated);
  ar.value(c.truncated);
  ar.value(c.covered_safe);
  ar.value(c.needed_cells);
  ar.value(c.active_count);
  ar.value(c.new_cells);
  ar.generator(c.rng);
  ar.generator(c.noise_rng);
  fixed_sequence(ar, c.pos, "positions");
  fixed_sequence(ar, c.active, "active flags");
  fixed_sequence(ar, c.damaged, "damaged flags");
  fixed_sequence(ar, c.frozen, "frozen steps");
  fixed_sequence(ar, c.loss, "coverage-loss steps");
  fixed_sequence(ar, c.code, "padded classes");
  fixed_sequence(ar, c.cover, "padded coverage");
  fixed_sequence(ar, c.occupancy, "padded occupancy");
  // Empty without frontier_features: states saved before the setting existed load unchanged.
  if (c.sh->config.frontier_features) fixed_sequence(ar, c.seen, "team memory");
  fields(ar, c.stats);
  fixed_sequence(ar, c.infos, "agent infos");
  fixed_sequence(ar, c.terminations, "terminations");
  fixed_sequence(ar, c.truncations, "truncations");
  const auto n = static_cast<std::size_t>(c.sh->config.num_agents);
  bounded_sequence(ar, c.events, n, "world events");
  bounded_sequence(ar, c.failures, n, "world failures");
  if constexpr (Ar::kLoading) {
    const int maps = c.sh->maps->size();
    if (c.map_index < 0 || c.map_index >= maps) {
      corrupt_state("map index " + std::to_string(c.map_index) + " of env " +
                    std::to_string(c.env) + ", expected 0.." + std::to_string(maps - 1));
    }
    c.map = &(*c.sh->maps)[c.map_index];
    for (const Cell& p : c.pos) {
      if (!c.map->inside(p)) {
        corrupt_state("position (" + std::to_string(p.x) + ", " + std::to_string(p.y) +
                      ") of env " + std::to_string(c.env) + " outside its map");
      }
    }
    c.fill_result();
  }
}

}  // namespace fmea::env::internal
