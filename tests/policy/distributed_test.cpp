#include "fmea/policy/distributed.hpp"
#include "fmea/policy/trainer.hpp"
#include "tiny_world.hpp"

#include <gtest/gtest.h>
#include <torch/torch.h>
#include <nlohmann/json.hpp>

#include <fcntl.h>
#include <netinet/in.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

extern char** environ;

namespace fmea::policy {
namespace {

// A port nobody listens on right now (bound to 0, read back, closed).
int free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  EXPECT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
  socklen_t len = sizeof(addr);
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  ::close(fd);
  return ntohs(addr.sin_port);
}

// tiny_world with `num_envs` worlds, 2 epochs, width 32, seed 5, in its own folder.
TrainConfig tiny(const std::string& method, int num_envs, const std::string& name) {
  TrainConfig c = tiny_world(method);
  c.seed = 5;
  c.num_envs = num_envs;
  c.epochs = 2;
  c.hidden = 32;
  c.out = ::testing::TempDir() + "/fmeanet-dist-" + name;
  std::filesystem::remove_all(c.out);
  std::filesystem::create_directories(c.out);
  return c;
}

// Rank r of a two-rank world that meets through a FileStore (the threads of one test).
DistributedOptions file_store_rank(const std::string& file, int r) {
  DistributedOptions o;
  o.rank = r;
  o.world_size = 2;
  o.file_store = file;
  o.timeout_seconds = 20;
  return o;
}

struct RankResult {
  nlohmann::json report;
  std::vector<torch::Tensor> parameters;
};

struct Job {
  std::vector<int> exit_codes;
  std::vector<std::string> stderr_text;
  std::vector<RankResult> ranks;
};

// distributed_worker, built beside this test binary.
std::string worker_path() {
  return (std::filesystem::read_symlink("/proc/self/exe").parent_path() / "distributed_worker")
      .string();
}

// Starts `world` distributed_worker processes on 127.0.0.1 (environment as torchrun sets it),
// waits for them and reads what each rank wrote.
Job run_job(const TrainConfig& config, int world, int iterations, const std::string& extra = "") {
  const std::string config_file = config.out + "/config.json";
  std::ofstream(config_file) << config_to_json(config).dump() << "\n";
  const std::string port = std::to_string(free_port());
  std::vector<pid_t> pids;
  for (int r = 0; r < world; ++r) {
    std::vector<std::string> env_strings = {
        "RANK=" + std::to_string(r), "WORLD_SIZE=" + std::to_string(world),
        "LOCAL_RANK=" + std::to_string(r), "MASTER_ADDR=127.0.0.1", "MASTER_PORT=" + port};
    for (char** e = environ; *e; ++e) {
      const std::string s = *e;
      if (s.rfind("RANK=", 0) != 0 && s.rfind("WORLD_SIZE=", 0) != 0 &&
          s.rfind("MASTER_", 0) != 0 && s.rfind("LOCAL_RANK=", 0) != 0) {
        env_strings.push_back(s);
      }
    }
    std::vector<std::string> args = {worker_path(), config_file, config.out + "/out",
                                     std::to_string(iterations), "20"};
    if (!extra.empty()) args.push_back(extra);
    std::vector<char*> argv, envp;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    for (auto& e : env_strings) envp.push_back(e.data());
    envp.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    const std::string err = config.out + "/stderr." + std::to_string(r);
    posix_spawn_file_actions_addopen(&actions, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    pid_t pid = 0;
    EXPECT_EQ(posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), envp.data()), 0);
    posix_spawn_file_actions_destroy(&actions);
    pids.push_back(pid);
  }
  Job job;
  for (int r = 0; r < world; ++r) {
    int status = 0;
    ::waitpid(pids[r], &status, 0);
    job.exit_codes.push_back(WIFEXITED(status) ? WEXITSTATUS(status) : -1);
    std::ifstream err(config.out + "/stderr." + std::to_string(r));
    std::stringstream text;
    text << err.rdbuf();
    job.stderr_text.push_back(text.str());
  }
  for (int r = 0; r < world; ++r) {
    const std::string out = config.out + "/out.rank" + std::to_string(r);
    if (!std::filesystem::exists(out + ".json")) continue;
    RankResult result;
    std::ifstream in(out + ".json");
    in >> result.report;
    torch::load(result.parameters, out + ".pt");
    job.ranks.push_back(std::move(result));
  }
  return job;
}

std::vector<double> flat(const semantics::Matrix& m) {
  return std::vector<double>(m.data(), m.data() + m.size());
}

TEST(Distributed, OptionsComeFromTheEnvironmentAsTorchrunSetsThem) {
  ::setenv("RANK", "1", 1);
  ::setenv("WORLD_SIZE", "3", 1);
  ::setenv("MASTER_ADDR", "10.0.0.7", 1);
  ::setenv("MASTER_PORT", "29611", 1);
  ::setenv("LOCAL_RANK", "1", 1);
  const auto o = distributed_options_from_environment();
  EXPECT_EQ(o.rank, 1);
  EXPECT_EQ(o.world_size, 3);
  EXPECT_EQ(o.master_addr, "10.0.0.7");
  EXPECT_EQ(o.master_port, 29611);
  EXPECT_EQ(o.local_rank, 1);
  ::setenv("WORLD_SIZE", "two", 1);
  try {
    distributed_options_from_environment();
    ADD_FAILURE() << "no error for WORLD_SIZE=two";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("WORLD_SIZE='two'"), std::string::npos) << e.what();
  }
  for (const char* v : {"RANK", "WORLD_SIZE", "MASTER_ADDR", "MASTER_PORT", "LOCAL_RANK"}) {
    ::unsetenv(v);
  }
  const auto defaults = distributed_options_from_environment();
  EXPECT_EQ(defaults.world_size, 1);
  EXPECT_EQ(defaults.rank, 0);
}

TEST(Distributed, InvalidOptionsAreRejectedWithTheField) {
  DistributedOptions o;
  o.world_size = 2;
  o.rank = 2;
  EXPECT_THROW(connect(o), std::invalid_argument);
  std::string error;
  EXPECT_FALSE(o.is_valid(&error));
  EXPECT_NE(error.find("rank"), std::string::npos) << error;
  o.rank = 0;
  o.master_port = 70000;
  EXPECT_FALSE(o.is_valid(&error));
  EXPECT_NE(error.find("master_port"), std::string::npos) << error;
}

TEST(Distributed, OneProcessIsTheLocalCommunicator) {
  const auto comm = connect(DistributedOptions{});
  EXPECT_EQ(comm->size(), 1);
  EXPECT_EQ(comm->rank(), 0);
  std::vector<double> v = {1.5, -2.0};
  comm->allreduce_sum(&v);
  EXPECT_EQ(v, (std::vector<double>{1.5, -2.0}));
  EXPECT_EQ(comm->allgather("abc"), std::vector<std::string>{"abc"});
}

// Two ranks in two threads of this process, meeting through a FileStore.
TEST(Distributed, CollectivesGiveTheDocumentedResults) {
  const std::string file = ::testing::TempDir() + "/fmeanet-dist-filestore";
  std::filesystem::remove(file);
  std::vector<double> sums[2];
  std::vector<std::string> gathered[2];
  torch::Tensor broadcast[2], mean[2];
  std::string errors[2];
  auto rank_main = [&](int r) {
    try {
      const DistributedOptions o = file_store_rank(file, r);
      const auto comm = connect(o);
      sums[r] = {1.0 + r, 10.0 * r};
      comm->allreduce_sum(&sums[r]);
      // Lengths differ, one is empty.
      gathered[r] = comm->allgather(r == 0 ? std::string("") : std::string("rank one\0x", 10));
      broadcast[r] = torch::full({3}, static_cast<float>(r + 1));
      auto second = torch::full({2, 2}, static_cast<float>(10 * (r + 1)));
      comm->broadcast({broadcast[r], second});
      broadcast[r] = torch::cat({broadcast[r], second.view({-1})});
      mean[r] = torch::arange(4, torch::kFloat32) * (r + 1);
      comm->allreduce_mean({mean[r]});
      comm->barrier();
      EXPECT_GE(comm->seconds_in_collectives(), 0.0);
    } catch (const std::exception& e) {
      errors[r] = e.what();
    }
  };
  std::thread t0(rank_main, 0), t1(rank_main, 1);
  t0.join();
  t1.join();
  ASSERT_EQ(errors[0] + errors[1], "");
  for (int r = 0; r < 2; ++r) {
    EXPECT_EQ(sums[r], (std::vector<double>{3.0, 10.0})) << "rank " << r;
    ASSERT_EQ(gathered[r].size(), 2u);
    EXPECT_EQ(gathered[r][0], "");
    EXPECT_EQ(gathered[r][1], std::string("rank one\0x", 10));
    EXPECT_TRUE(torch::equal(broadcast[r], torch::tensor({1.f, 1.f, 1.f, 10.f, 10.f, 10.f, 10.f})))
        << broadcast[r];
    EXPECT_TRUE(torch::allclose(mean[r], torch::tensor({0.f, 1.5f, 3.f, 4.5f}))) << mean[r];
  }
}

TEST(Distributed, RanksWithDifferentConfigsAreRejectedWithTheKey) {
  const std::string file = ::testing::TempDir() + "/fmeanet-dist-config-filestore";
  std::filesystem::remove(file);
  std::string errors[2];
  auto rank_main = [&](int r) {
    try {
      const DistributedOptions o = file_store_rank(file, r);
      auto config = tiny("fmea-net", 2 + r, "config-" + std::to_string(r));
      Trainer trainer(config, connect(o));
    } catch (const std::invalid_argument& e) {
      errors[r] = e.what();
    }
  };
  std::thread t0(rank_main, 0), t1(rank_main, 1);
  t0.join();
  t1.join();
  for (int r = 0; r < 2; ++r) {
    EXPECT_NE(errors[r].find("rank 1 has another config than rank 0: num_envs is 3 there, 2"),
              std::string::npos)
        << "rank " << r << ": " << errors[r];
  }
}

TEST(Distributed, AnUnreachableStoreIsAnErrorNamingAddressPortAndRankNotAHang) {
  DistributedOptions o;
  o.world_size = 2;
  o.rank = 1;
  o.master_port = free_port();
  o.timeout_seconds = 1.0;
  const auto start = std::chrono::steady_clock::now();
  try {
    connect(o);
    ADD_FAILURE() << "connected to a store nobody runs";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("rank 1 of 2"), std::string::npos) << what;
    EXPECT_NE(what.find("127.0.0.1:" + std::to_string(o.master_port)), std::string::npos) << what;
  }
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 15.0);
}

TEST(Distributed, APeerThatDiesIsAnErrorNotAHang) {
  const auto config = tiny("fmea-net", 2, "dead-peer");
  const auto job = run_job(config, 2, 1, "--exit-after-connect");
  ASSERT_EQ(job.exit_codes.size(), 2u);
  EXPECT_EQ(job.exit_codes[1], 0);
  EXPECT_EQ(job.exit_codes[0], 1) << job.stderr_text[0];
  EXPECT_NE(job.stderr_text[0].find("rank 0 of 2 (store 127.0.0.1:"), std::string::npos)
      << job.stderr_text[0];
}

// After several updates of several minibatches, both ranks hold bit-identical parameters and
// tables and log the same reduced metrics: fmea-net (calibration on every rank) and
// mappo-lagrangian (cost critic, cost normalizer, multiplier from the reduced episode cost).
TEST(Distributed, RanksStayBitIdenticalOverSeveralUpdates) {
  for (const std::string method : {"fmea-net", "mappo-lagrangian"}) {
    SCOPED_TRACE(method);
    const auto config = tiny(method, 4, "identical-" + method);
    const auto job = run_job(config, 2, 3);
    ASSERT_EQ(job.ranks.size(), 2u) << job.stderr_text[0] << job.stderr_text[1];
    const auto& a = job.ranks[0].report;
    const auto& b = job.ranks[1].report;
    EXPECT_EQ(a["hash"], b["hash"]);
    EXPECT_EQ(a["w_cm"], b["w_cm"]);
    EXPECT_EQ(a["w_me"], b["w_me"]);
    EXPECT_EQ(a["agent_steps"].get<std::int64_t>(), 3 * 2 * 4 * 32 * 2);
    const auto& columns = iteration_log_columns();
    for (std::size_t i = 0; i < columns.size(); ++i) {
      if (columns[i].rfind("time/", 0) == 0 || columns[i] == "charts/SPS") {
        continue;
      }
      EXPECT_EQ(a["log"][i], b["log"][i]) << columns[i];
    }
    Trainer reference(config);
    if (method == "fmea-net") {
      // Calibration ran on both ranks' events: the tables left the prior.
      EXPECT_NE(a["w_cm"].get<std::vector<double>>(), flat(reference.semantics().prior().w_cm));
    } else {
      const auto i = static_cast<std::size_t>(
          std::find(columns.begin(), columns.end(), "charts/lagrange_multiplier") -
          columns.begin());
      EXPECT_GT(a["log"][i].get<double>(), 0.0) << "the multiplier never moved";
    }
  }
}

// A two-process run checkpointed after 2 iterations and resumed (each rank its own worlds from
// the one checkpoint folder) ends where the uninterrupted run ends, bit for bit.
TEST(Distributed, ResumeOfATwoProcessRunContinuesExactly) {
  const auto straight = run_job(tiny("fmea-net", 4, "straight"), 2, 3);
  const auto config = tiny("fmea-net", 4, "resumed");
  const auto resumed = run_job(config, 2, 3, "--checkpoint-after=2");
  ASSERT_EQ(straight.ranks.size(), 2u) << straight.stderr_text[0] << straight.stderr_text[1];
  ASSERT_EQ(resumed.ranks.size(), 2u) << resumed.stderr_text[0] << resumed.stderr_text[1];
  EXPECT_TRUE(std::filesystem::exists(config.out + "/out.checkpoint/env.rank1.bin"));
  for (int r = 0; r < 2; ++r) {
    EXPECT_EQ(resumed.ranks[r].report["hash"], straight.ranks[r].report["hash"]) << "rank " << r;
    EXPECT_EQ(resumed.ranks[r].report["w_cm"], straight.ranks[r].report["w_cm"]) << "rank " << r;
  }
  // One process cannot resume it.
  try {
    Trainer::resume(config.out + "/out.checkpoint");
    ADD_FAILURE() << "resumed a two-process checkpoint in one process";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("2 processes"), std::string::npos) << e.what();
  }
}

// Two ranks with B/2 worlds each and one rank with B worlds, same seed, see the same worlds
// (rank r's are worlds r*B/2 .. of the one-process run) and the same action draws. With one epoch
// of one full-batch minibatch the update does not depend on the minibatch shuffle, so after one
// iteration the networks agree up to float summation order (the batched forward passes and the
// gradient sums are split differently), and the tables, calibrated on the same events in the same
// order, agree exactly.
TEST(Distributed, TwoRanksWithHalfTheWorldsGiveTheOneProcessUpdate) {
  auto config = tiny("fmea-net", 4, "equivalent");
  config.epochs = 1;
  config.minibatch = 8 * 32 * 2;  // all worlds x steps x agents of the one-process run
  const auto job = run_job(config, 2, 1);
  ASSERT_EQ(job.ranks.size(), 2u) << job.stderr_text[0] << job.stderr_text[1];

  auto one = config;
  one.num_envs = 8;
  Trainer initial(one);
  Trainer single(one);
  const IterationLog log = single.iterate();
  const auto params = single.network()->parameters();
  const auto before = initial.network()->parameters();
  const auto& got = job.ranks[0].parameters;
  ASSERT_EQ(got.size(), params.size());
  double moved = 0.0, diff = 0.0;
  for (std::size_t i = 0; i < params.size(); ++i) {
    moved = std::max(moved, (params[i] - before[i]).abs().max().item<double>());
    diff = std::max(diff, (params[i] - got[i]).abs().max().item<double>());
  }
  auto text = [](double x) {
    std::ostringstream o;
    o << x;
    return o.str();
  };
  RecordProperty("max_parameter_change", text(moved));
  RecordProperty("max_parameter_difference", text(diff));
  EXPECT_GT(moved, 1e-4) << "the update did not move the network";
  EXPECT_LT(diff, 1e-5) << "largest parameter difference, update size " << moved;
  EXPECT_EQ(job.ranks[0].report["w_cm"].get<std::vector<double>>(),
            flat(single.semantics().current().w_cm));
  EXPECT_EQ(job.ranks[0].report["w_me"].get<std::vector<double>>(),
            flat(single.semantics().current().w_me));
  const auto values = iteration_log_values(log);
  const auto& columns = iteration_log_columns();
  const auto& reduced = job.ranks[0].report["log"];
  for (const char* exact : {"agent_steps", "charts/episodes", "calibration/events"}) {
    const auto i = static_cast<std::size_t>(std::find(columns.begin(), columns.end(), exact) -
                                            columns.begin());
    EXPECT_EQ(reduced[i].get<double>(), values[i]) << exact;
  }
  for (const char* close :
       {"charts/module_risk", "losses/value_loss", "losses/policy_loss", "losses/cause",
        "losses/entropy"}) {
    const auto i = static_cast<std::size_t>(std::find(columns.begin(), columns.end(), close) -
                                            columns.begin());
    EXPECT_NEAR(reduced[i].get<double>(), values[i], 1e-4 * (1.0 + std::abs(values[i]))) << close;
  }
}

}  // namespace
}  // namespace fmea::policy
