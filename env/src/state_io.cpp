#include "state_io.hpp"

#include <locale>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace fmea::env::internal {

std::uint64_t fnv1a(const void* data, std::size_t size, std::uint64_t h) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < size; ++i) {
    h ^= p[i];
    h *= 1099511628211ULL;
  }
  return h;
}

void corrupt_state(const std::string& what) {
  throw std::invalid_argument("VecEnv::load_state: corrupt state: " + what);
}

// The standard fixes what operator<< of an engine writes (its state as decimal numbers), not how
// it stores it; the words are kept in binary and put back into text to load. The classic locale
// keeps digit grouping of a global locale out of the numbers.
void StateWriter::generator(const std::mt19937_64& rng) {
  std::ostringstream os;
  os.imbue(std::locale::classic());
  os << rng;
  std::istringstream is(os.str());
  is.imbue(std::locale::classic());
  std::vector<std::uint64_t> words;
  for (std::uint64_t w = 0; is >> w;) words.push_back(w);
  value(static_cast<std::uint64_t>(words.size()));
  bulk(words.data(), words.size());
}

void StateWriter::generator(const FastRng& rng) {
  const auto s = rng.state();
  bulk(s.data(), s.size());
}

void StateReader::kind(EffectKind& k) {
  std::int32_t v = 0;
  value(v);
  if (v < static_cast<std::int32_t>(EffectKind::kNone) ||
      v > static_cast<std::int32_t>(EffectKind::kAbort)) {
    corrupt_state("effect kind " + std::to_string(v) + ", expected 0..4");
  }
  k = static_cast<EffectKind>(v);
}

void StateReader::text(std::string& s) {
  std::uint64_t n = 0;
  value(n);
  if (n > remaining()) corrupt_state("a text of " + std::to_string(n) + " bytes runs past its end");
  s.assign(p_, static_cast<std::size_t>(n));
  p_ += n;
}

void StateReader::generator(std::mt19937_64& rng) {
  std::vector<std::uint64_t> words;
  bounded(words, remaining() / sizeof(std::uint64_t), "a generator state");
  bulk(words.data(), words.size());
  std::ostringstream os;
  os.imbue(std::locale::classic());
  for (std::size_t i = 0; i < words.size(); ++i) os << (i ? " " : "") << words[i];
  std::istringstream is(os.str());
  is.imbue(std::locale::classic());
  std::mt19937_64 loaded;
  is >> loaded;
  std::string rest;
  if (is.fail() || (is >> rest, !rest.empty())) {
    corrupt_state("a generator state of " + std::to_string(words.size()) +
                  " words that std::mt19937_64 does not read");
  }
  rng = loaded;
}

void StateReader::generator(FastRng& rng) {
  std::array<std::uint64_t, 4> s{};
  bulk(s.data(), s.size());
  rng.set_state(s);
}

}  // namespace fmea::env::internal
