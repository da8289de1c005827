// Adam over groups of parameters, each group stepped as one flat tensor.
//
// torch::optim::Adam costs about ten tensor operations per parameter per step, and with gradient
// clipping and zeroing a dozen; for the FMEA-Net actor-critic (26 parameter tensors, 184k values)
// that per-operation overhead, not the arithmetic, was most of the optimizer's time
// (bench/train_bench, BM_OptimizerStep). FlatAdam keeps one torch::optim::Adam whose parameters
// are one flat tensor per group. A step gathers the group's gradients into the flat gradient (one
// concatenation), lets the caller reduce it (data parallel) and clip it, runs Adam's own step on
// the flat tensors, and writes the new values back into the parameters.
//
// The parameters stay the source of truth: they are gathered afresh at every step, so loading a
// checkpoint, broadcasting, or another optimizer moving some of them between steps is seen. Only
// Adam's moments live here. The arithmetic per element is Adam's, unchanged.
#pragma once

#include <torch/optim/adam.h>

#include <string>
#include <vector>

namespace fmea::policy {

class FlatAdam {
 public:
  struct Group {
    std::vector<torch::Tensor> params;
    double lr = 1e-3;
  };

  explicit FlatAdam(std::vector<Group> groups);

  // Clears the parameters' gradients (sets them undefined: backward then writes fresh ones).
  void zero_grad();
  // Copies the parameters' gradients into the flat gradients (an undefined gradient counts as
  // zero) and returns those, one per group, to be changed in place (e.g. averaged over ranks).
  const std::vector<torch::Tensor>& gather_gradients();
  // Scales the gathered gradients so that their joint L2 norm is at most `max_norm`, like
  // torch::nn::utils::clip_grad_norm_; returns the norm before clipping.
  double clip_gathered_norm(double max_norm);
  // One Adam step on the gathered gradients; writes the parameters.
  void step();

  // torch::save / torch::load of the flat optimizer. `load` also reads an optimizer file written
  // by torch::save of a per-parameter torch::optim::Adam over the same groups (checkpoints made
  // before FlatAdam) and converts its moments; anything else is an error naming `path`, and so
  // is a path that is not a regular file (a FIFO, a device, a folder: refused before it is
  // opened). `load_bytes` loads the content of such a file read already, `where` naming it.
  void save(const std::string& path) const;
  void load(const std::string& path);
  void load_bytes(const std::string& bytes, const std::string& where);

  std::int64_t size(std::size_t group) const { return flat_[group].numel(); }

 private:
  std::vector<Group> groups_;
  std::vector<torch::Tensor> flat_;       // one per group: the values
  std::vector<torch::Tensor> flat_grad_;  // one per group: the gradients
  std::unique_ptr<torch::optim::Adam> adam_;
};

}  // namespace fmea::policy
