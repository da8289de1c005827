// Checkpoints you can trust (issue 14, part 3): every file of a checkpoint is recorded in
// state.json with its size and CRC-32 and verified before anything is loaded; a damaged file is
// refused naming it, and a checkpoint without checksums only loads when asked to.
#include "fmea/policy/trainer.hpp"
#include "fmea/semantics/json_io.hpp"
#include "tiny_world.hpp"

#include <sys/stat.h>
#include <zlib.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

namespace fmea::policy {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

std::string read_bytes(const std::string& path) { return semantics::read_file(path); }

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

// state.json's own "crc32" recomputed after a change (docs/formats.md: the CRC-32 of the compact
// dump of every other key), so that the checks behind it are reached.
// CRC-32 of `text` as state.json writes it (8 lowercase hex digits).
std::string crc_hex(const std::string& text) {
  char hex[9];
  std::snprintf(hex, sizeof hex, "%08lx",
                ::crc32(0L, reinterpret_cast<const Bytef*>(text.data()),
                        static_cast<uInt>(text.size())));
  return hex;
}

void reseal(nlohmann::json* state) {
  state->erase("crc32");
  (*state)["crc32"] = crc_hex(state->dump());
}

// A checkpoint of one iteration of a tiny GRU-actor run (so that every kind of file is there),
// saved once per test binary; each test works on its own copy.
class CheckpointTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    TrainConfig c = tiny_world("fmea-net");
    c.num_envs = 2;
    c.actor_gru = true;
    c.gru_chunk = 8;
    c.seed = 11;
    c.out = ::testing::TempDir() + "/fmeanet-checkpoint-test";
    fs::remove_all(c.out);
    Trainer trainer(c);
    trainer.iterate();
    original_ = c.out + "/original";
    trainer.save_checkpoint(original_);
    hash_ = trainer.parameter_hash();
  }

  void SetUp() override {
    dir_ = ::testing::TempDir() + "/fmeanet-checkpoint-test/" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::remove_all(dir_);
    fs::copy(original_, dir_);
  }

  std::vector<std::string> files() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir_)) names.push_back(e.path().filename());
    std::sort(names.begin(), names.end());
    return names;
  }

  // The message of Trainer::resume's refusal (a failure if it loads).
  std::string refusal() const {
    try {
      Trainer::resume(dir_);
    } catch (const std::exception& e) {
      return e.what();
    }
    ADD_FAILURE() << dir_ << " loaded";
    return "";
  }

  static inline std::string original_;
  static inline std::uint64_t hash_ = 0;
  std::string dir_;
};

TEST_F(CheckpointTest, IntactCheckpointLoadsTheSameParameters) {
  EXPECT_EQ(files(), (std::vector<std::string>{"actor_state.bin", "calibration_buffer.jsonl",
                                               "config.json", "env.bin", "model.pt",
                                               "optimizer.pt", "semantics.json", "state.json"}));
  const auto state = nlohmann::json::parse(read_bytes(dir_ + "/state.json"));
  EXPECT_EQ(state["format"].get<int>(), 2);
  EXPECT_EQ(state["files"].size(), 7u);  // every file but state.json itself
  for (const auto& [name, record] : state["files"].items()) {
    EXPECT_EQ(record["bytes"].get<std::uintmax_t>(), fs::file_size(dir_ + "/" + name)) << name;
  }
  EXPECT_EQ(Trainer::resume(dir_)->parameter_hash(), hash_);
}

// One flipped byte (first, middle, last) in any file of the checkpoint is refused, naming it.
TEST_F(CheckpointTest, AFlippedByteInAnyFileIsRefusedNamingTheFile) {
  for (const auto& name : files()) {
    const std::string path = dir_ + "/" + name;
    const std::string good = read_bytes(path);
    ASSERT_FALSE(good.empty()) << name;
    for (const std::size_t at : {std::size_t{0}, good.size() / 2, good.size() - 1}) {
      std::string bad = good;
      bad[at] = static_cast<char>(bad[at] ^ 0x20);
      write_bytes(path, bad);
      const std::string why = refusal();
      EXPECT_THAT(why, HasSubstr(path)) << "byte " << at;
      if (name != "state.json") {
        EXPECT_THAT(why, HasSubstr("damaged: CRC-32")) << why;
      }
    }
    write_bytes(path, good);
  }
  EXPECT_EQ(Trainer::resume(dir_)->parameter_hash(), hash_);
}

// A changed value in state.json that is still well-formed and in range (here one digit of the
// RNG state, or of agent_steps) is caught by state.json's own CRC-32.
TEST_F(CheckpointTest, AChangedValueInStateJsonIsCaughtByItsOwnChecksum) {
  const std::string path = dir_ + "/state.json";
  auto state = nlohmann::json::parse(read_bytes(path));
  state["agent_steps"] = state["agent_steps"].get<std::int64_t>() + 1;
  write_bytes(path, state.dump(2));
  EXPECT_THAT(refusal(), HasSubstr(path + ": damaged: its content's CRC-32 is "));
  state = nlohmann::json::parse(read_bytes(original_ + "/state.json"));
  std::string rng = state["rng"];
  const auto digit = rng.find_first_of("123456789", rng.size() / 2);
  ASSERT_NE(digit, std::string::npos);
  rng[digit] = rng[digit] == '9' ? '8' : static_cast<char>(rng[digit] + 1);
  state["rng"] = rng;
  write_bytes(path, state.dump(2));
  EXPECT_THAT(refusal(), HasSubstr(path + ": damaged"));
}

TEST_F(CheckpointTest, ATruncatedOrMissingFileIsRefusedNamingIt) {
  for (const auto& name : files()) {
    const std::string path = dir_ + "/" + name;
    const std::string good = read_bytes(path);
    // Two bytes: state.json's last one is a newline that does not change its content.
    write_bytes(path, good.substr(0, good.size() - 2));
    const std::string why = refusal();
    EXPECT_THAT(why, HasSubstr(path)) << why;
    if (name != "state.json") {
      EXPECT_THAT(why, HasSubstr("bytes, state.json records " + std::to_string(good.size()) +
                                 " (truncated)"));
    }
    write_bytes(path, "");
    EXPECT_THAT(refusal(), HasSubstr(path));
    fs::remove(path);
    EXPECT_THAT(refusal(), HasSubstr(name));
    write_bytes(path, good);
  }
  EXPECT_EQ(Trainer::resume(dir_)->parameter_hash(), hash_);
}

// A FIFO, a device or a folder in place of any file of a checkpoint is refused naming the file
// and what it is, before it is opened: opening a FIFO would wait for a writer forever.
TEST_F(CheckpointTest, AFileThatIsNotARegularFileIsRefusedWithoutBlocking) {
  for (const auto& name : files()) {
    const std::string path = dir_ + "/" + name;
    const std::string good = read_bytes(path);
    fs::remove(path);
    ASSERT_EQ(::mkfifo(path.c_str(), 0600), 0);
    EXPECT_THAT(refusal(), HasSubstr(path + ": is a FIFO, expected a regular file"));
    fs::remove(path);
    fs::create_directory(path);
    EXPECT_THAT(refusal(), HasSubstr(path + ": is a directory, expected a regular file"));
    fs::remove(path);
    write_bytes(path, good);
  }
  // The checkpoint's config.json as `fmeanet eval` reads it.
  const std::string config = dir_ + "/config.json";
  fs::rename(config, config + ".bak");
  ASSERT_EQ(::mkfifo(config.c_str(), 0600), 0);
  EXPECT_THAT([&] { load_config_file(config); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr(config + ": is a FIFO")));
  fs::remove(config);
  fs::rename(config + ".bak", config);
  EXPECT_EQ(Trainer::resume(dir_)->parameter_hash(), hash_);
}

// The manifest itself is checked: file names stay inside the folder, every file the run needs
// is listed, and records are well-formed.
TEST_F(CheckpointTest, TheFileListIsChecked) {
  const std::string path = dir_ + "/state.json";
  const auto good = nlohmann::json::parse(read_bytes(path));
  const auto refused_with = [&](const std::function<void(nlohmann::json&)>& change,
                                const std::string& expect) {
    auto j = good;
    change(j);
    if (j.contains("crc32")) reseal(&j);
    write_bytes(path, j.dump(2));
    EXPECT_THAT(refusal(), HasSubstr(expect));
  };
  refused_with([](auto& j) { j["files"]["../model.pt"] = j["files"]["model.pt"]; },
               "'files.../model.pt': expected a plain file name");
  refused_with([](auto& j) { j["files"].erase("model.pt"); },
               "not a whole checkpoint (state.json lists no model.pt)");
  refused_with([](auto& j) { j["files"].erase("actor_state.bin"); }, "lists no actor_state.bin");
  refused_with([](auto& j) { j["files"]["env.bin"]["crc32"] = "XYZ"; },
               "'files.env.bin' must be {\"bytes\": an integer >= 0, \"crc32\": 8 lowercase");
  refused_with([](auto& j) { j["files"]["env.bin"]["bytes"] = -1; }, "'files.env.bin' must be");
  refused_with([](auto& j) { j["files"] = nlohmann::json::object(); }, "'files' must be");
  refused_with([](auto& j) { j["format"] = 3; }, "'format' must be an integer in [2, 2]");
  refused_with([](auto& j) { j["extra"] = 1; }, "unknown key 'extra'");
  refused_with([](auto& j) { j.erase("crc32"); }, "'crc32' must be 8 lowercase hex digits");
  refused_with([](auto& j) { j["iteration"] = -5; }, "'iteration' must be an integer in [0, ");
  refused_with([](auto& j) { j["rng"] = "1 2 3"; }, "'rng' must be the generator's state");
}

// A checkpoint from before checksums (format 1) cannot be verified: refused unless the user asks
// for it with FMEA_ACCEPT_UNVERIFIED_CHECKPOINT=1, and then it loads as it did.
TEST_F(CheckpointTest, ACheckpointWithoutChecksumsIsRefusedUnlessAccepted) {
  auto state = nlohmann::json::parse(read_bytes(dir_ + "/state.json"));
  for (const char* key : {"format", "files", "crc32"}) state.erase(key);
  write_bytes(dir_ + "/state.json", state.dump(2));
  EXPECT_THAT(refusal(), HasSubstr("written before checkpoints carried checksums"));
  ::setenv("FMEA_ACCEPT_UNVERIFIED_CHECKPOINT", "1", 1);
  std::uint64_t hash = 0;
  EXPECT_NO_THROW(hash = Trainer::resume(dir_)->parameter_hash());
  ::unsetenv("FMEA_ACCEPT_UNVERIFIED_CHECKPOINT");
  EXPECT_EQ(hash, hash_);
  // Checksum keys without a format are not a format-1 file.
  state["files"] = nlohmann::json::object();
  write_bytes(dir_ + "/state.json", state.dump(2));
  EXPECT_THAT(refusal(), HasSubstr("'files' without \"format\": 2"));
}

TEST_F(CheckpointTest, SavingReplacesTheOldCheckpointWholeAndNeverAFile) {
  auto trainer = Trainer::resume(dir_);
  trainer->iterate();
  trainer->save_checkpoint(dir_);
  EXPECT_FALSE(fs::exists(dir_ + ".tmp"));
  EXPECT_FALSE(fs::exists(dir_ + ".old"));
  EXPECT_EQ(Trainer::resume(dir_)->iteration(), 2);
  const std::string file = dir_ + "-file";
  write_bytes(file, "not a folder");
  try {
    trainer->save_checkpoint(file);
    ADD_FAILURE() << "replaced a file";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr(file + ": exists and is not a folder; refusing to replace"));
  }
  EXPECT_EQ(read_bytes(file), "not a folder");
}

// A checkpoint written before session 9 has no "frontier_features" and no "state_encoder" in its
// config.json; it was trained without the features and with the strided encoder, and loads so
// (with today's defaults instead its network would not match model.pt).
TEST(CheckpointConfig, KeysAddedSinceLoadAsTheCheckpointWasTrained) {
  TrainConfig c = tiny_world("fmea-net");
  c.num_envs = 2;
  c.seed = 12;
  c.frontier_features = false;
  c.state_encoder = "strided";
  c.out = ::testing::TempDir() + "/fmeanet-checkpoint-keys";
  fs::remove_all(c.out);
  Trainer trainer(c);
  trainer.iterate();
  const std::string dir = c.out + "/checkpoint";
  trainer.save_checkpoint(dir);

  auto config = nlohmann::json::parse(read_bytes(dir + "/config.json"));
  ASSERT_TRUE(config.contains("frontier_features") && config.contains("state_encoder"));
  config.erase("frontier_features");
  config.erase("state_encoder");
  const std::string text = config.dump(2);
  write_bytes(dir + "/config.json", text);
  auto state = nlohmann::json::parse(read_bytes(dir + "/state.json"));
  state["files"]["config.json"] = {{"bytes", text.size()}, {"crc32", crc_hex(text)}};
  reseal(&state);
  write_bytes(dir + "/state.json", state.dump(2));

  const auto resumed = Trainer::resume(dir);
  EXPECT_FALSE(resumed->config().frontier_features);
  EXPECT_EQ(resumed->config().state_encoder, "strided");
  EXPECT_EQ(resumed->parameter_hash(), trainer.parameter_hash());
  ASSERT_TRUE(TrainConfig{}.frontier_features);  // the defaults differ, so this tests the loader
  ASSERT_EQ(TrainConfig{}.state_encoder, "patch");
}

}  // namespace
}  // namespace fmea::policy
