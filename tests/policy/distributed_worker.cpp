// One rank of a data-parallel run, started by distributed_test.cpp: joins the job the
// environment describes (RANK, WORLD_SIZE, MASTER_ADDR, MASTER_PORT), runs ITERATIONS
// iterations of the config in CONFIG_JSON and writes what the test compares to
// OUT.rank<R>.json (parameter hash, tables, last log row) and OUT.rank<R>.pt (the parameters).
//
//   distributed_worker CONFIG_JSON OUT ITERATIONS [TIMEOUT_S] [--exit-after-connect |
//                      --checkpoint-after=K]
//
// --exit-after-connect: rank 1 leaves right after the rendezvous (a peer that dies).
// --checkpoint-after=K: after K iterations every rank saves a checkpoint to OUT.checkpoint and
// continues in a trainer resumed from it.
#include "fmea/policy/distributed.hpp"
#include "fmea/policy/trainer.hpp"

#include <torch/serialize.h>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>

int main(int argc, char** argv) {
  using namespace fmea::policy;
  if (argc < 4) {
    std::cerr << "usage: distributed_worker CONFIG_JSON OUT ITERATIONS [TIMEOUT_S] "
                 "[--exit-after-connect]\n";
    return 2;
  }
  try {
    auto options = distributed_options_from_environment();
    if (argc > 4) options.timeout_seconds = std::stod(argv[4]);
    const std::string mode = argc > 5 ? argv[5] : "";
    const std::string checkpoint_flag = "--checkpoint-after=";
    const int checkpoint_after =
        mode.rfind(checkpoint_flag, 0) == 0 ? std::stoi(mode.substr(checkpoint_flag.size())) : -1;
    auto comm = connect(options);
    if (mode == "--exit-after-connect" && comm->rank() == 1) std::_Exit(0);
    auto owned = std::make_unique<Trainer>(load_config_file(argv[1]), comm);
    IterationLog log;
    for (int i = 0; i < std::stoi(argv[3]); ++i) {
      if (i == checkpoint_after) {
        const std::string dir = std::string(argv[2]) + ".checkpoint";
        owned->save_checkpoint(dir);
        comm->barrier();  // rank 0 has written it
        owned = Trainer::resume(dir, comm);
      }
      log = owned->iterate();
    }
    const Trainer& trainer = *owned;
    const std::string out = std::string(argv[2]) + ".rank" + std::to_string(comm->rank());
    std::vector<torch::Tensor> params;
    for (const auto& p : owned->network()->parameters()) params.push_back(p.detach().clone());
    torch::save(params, out + ".pt");
    const auto& tables = trainer.semantics().current();
    nlohmann::json j = {
        {"hash", std::to_string(trainer.parameter_hash())},
        {"w_cm", std::vector<double>(tables.w_cm.data(), tables.w_cm.data() + tables.w_cm.size())},
        {"w_me", std::vector<double>(tables.w_me.data(), tables.w_me.data() + tables.w_me.size())},
        {"log", iteration_log_values(log)},
        {"agent_steps", trainer.agent_steps()}};
    std::ofstream(out + ".json") << j.dump() << "\n";
  } catch (const std::exception& e) {
    std::cerr << "distributed_worker: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
