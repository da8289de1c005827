// fmeanet._policy: a trained policy from Python (fmeanet.policy wraps it). A second extension so
// that `import fmeanet` never loads LibTorch: only `import fmeanet.policy` does, and it needs no
// PyTorch (the network runs in the C++ library, on NumPy arrays). C++ exceptions become Python
// ones through the translators _fmeanet registered (pybind11 shares them between modules; the
// package imports _fmeanet first): bad input ValueError, misuse RuntimeError.
//
// Policy.load(dir) resumes the checkpoint read-only (Trainer::resume): its network, with the
// checkpoint's current tables as the FMEA layer's, in eval mode. forward() is stateless (the
// GRU state is the caller's, as in the TorchScript export); sampling lives in fmeanet/policy.py.
#include "bindings.hpp"
#include "validate.hpp"

#include "fmea/env/config.hpp"
#include "fmea/policy/config.hpp"
#include "fmea/policy/export.hpp"
#include "fmea/policy/trainer.hpp"

#include <nlohmann/json.hpp>
#include <pybind11/stl.h>
#include <torch/torch.h>

#include <cstring>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

namespace py = pybind11;

namespace fmea::python {
namespace {

struct PyPolicy {
  std::unique_ptr<policy::Trainer> trainer;
  ExclusiveUse exclusive{"Policy"};
};

// A C-contiguous float32 copy of `a` (any float or integer dtype) with the given trailing shape:
// rows x tail, rows from the leading dimension(s). `what` names the argument in errors.
py::array_t<float, py::array::c_style | py::array::forcecast> float_rows(
    const py::handle& a, std::vector<py::ssize_t> tail, const char* what) {
  if (!py::isinstance<py::array>(a)) {
    throw std::invalid_argument(std::string(what) + ": expected a NumPy array, got " +
                                type_name(a));
  }
  const auto in = py::reinterpret_borrow<py::array>(a);
  const char kind = in.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u' && kind != 'b') {
    throw std::invalid_argument(std::string(what) + ": expected a numeric array, got dtype " +
                                py::str(in.dtype()).cast<std::string>());
  }
  auto out = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(in);
  std::string expected = "(rows";
  for (auto d : tail) expected += ", " + std::to_string(d);
  expected += ")";
  const auto nd = static_cast<py::ssize_t>(tail.size());
  bool ok = out.ndim() == nd + 1;
  for (py::ssize_t i = 0; ok && i < nd; ++i) {
    ok = out.shape(i + 1) == tail[static_cast<std::size_t>(i)];
  }
  if (!ok) {
    throw std::invalid_argument(std::string(what) + ": expected shape " + expected +
                                " (this policy's), got " + shape_text(out));
  }
  return out;
}

torch::Tensor wrap(const py::array_t<float, py::array::c_style | py::array::forcecast>& a) {
  std::vector<int64_t> sizes(a.shape(), a.shape() + a.ndim());
  return torch::from_blob(const_cast<float*>(a.data()), sizes, torch::kFloat32);
}

py::array_t<float> to_numpy(const torch::Tensor& t) {
  const auto c = t.contiguous();
  std::vector<py::ssize_t> shape(c.sizes().begin(), c.sizes().end());
  py::array_t<float> out(shape);
  std::memcpy(out.mutable_data(), c.data_ptr<float>(), sizeof(float) * c.numel());
  return out;
}

py::dict shape_dict(const policy::NetworkShape& s) {
  py::dict d;
  d["view_channels"] = s.view_channels;
  d["view_size"] = s.view_size;
  d["agent_features"] = s.agent_features;
  d["num_causes"] = s.num_causes;
  d["num_modes"] = s.num_modes;
  d["num_effects"] = s.num_effects;
  d["num_targets"] = s.num_targets;
  d["num_actions"] = s.num_actions;
  d["hidden"] = s.hidden;
  d["actor_heads"] = s.actor_heads;
  d["actor_gru"] = s.actor_gru;
  d["use_tables"] = s.use_tables;
  d["use_context"] = s.use_context;
  return d;
}

}  // namespace
}  // namespace fmea::python

PYBIND11_MODULE(_policy, m) {
  using fmea::python::PyPolicy;
  using Use = fmea::python::ExclusiveUse::Use;
  namespace policy = fmea::policy;
  m.doc() = "fmeanet._policy: trained FMEA-Net policies (LibTorch); use fmeanet.policy";
  py::class_<PyPolicy>(m, "Policy")
      .def_static(
          "load",
          [](const std::string& dir) {
            auto p = std::make_unique<PyPolicy>();
            {
              py::gil_scoped_release release;
              p->trainer = policy::Trainer::resume(dir);
              p->trainer->network()->eval();
            }
            return p;
          },
          py::arg("path"))
      .def(
          "forward",
          [](PyPolicy& p, const py::handle& view, const py::handle& features,
             const py::object& hidden) {
            const Use use(p.exclusive, "Policy.forward");
            auto& net = p.trainer->network();
            const policy::NetworkShape& s = net->shape();
            const auto v = fmea::python::float_rows(
                view, {s.view_channels, s.view_size, s.view_size}, "view");
            const auto f = fmea::python::float_rows(features, {s.agent_features}, "features");
            if (v.shape(0) != f.shape(0)) {
              throw std::invalid_argument("view has " + std::to_string(v.shape(0)) +
                                          " rows, features " + std::to_string(f.shape(0)) +
                                          ": expected one row of each per agent");
            }
            const auto rows = v.shape(0);
            if (s.actor_heads > 1 && rows % s.actor_heads != 0) {
              throw std::invalid_argument(
                  "this policy has " + std::to_string(s.actor_heads) +
                  " actor heads (one per agent): expected rows b * N + i, a multiple of " +
                  std::to_string(s.actor_heads) + ", got " + std::to_string(rows));
            }
            std::optional<py::array_t<float, py::array::c_style | py::array::forcecast>> h;
            if (s.actor_gru && !hidden.is_none()) {
              h = fmea::python::float_rows(hidden, {s.hidden}, "hidden");
              if (h->shape(0) != rows) {
                throw std::invalid_argument("hidden has " + std::to_string(h->shape(0)) +
                                            " rows, expected " + std::to_string(rows));
              }
            } else if (!s.actor_gru && !hidden.is_none()) {
              throw std::invalid_argument("hidden: this policy's actor is feedforward (no state)");
            }
            policy::PolicyOutput out;
            {
              py::gil_scoped_release release;
              torch::InferenceMode guard;
              const torch::Tensor state =
                  s.actor_gru ? (h ? fmea::python::wrap(*h) : torch::zeros({rows, s.hidden}))
                              : torch::Tensor();
              out = net->act(fmea::python::wrap(v), fmea::python::wrap(f), state);
            }
            py::dict d;
            d["logits"] = fmea::python::to_numpy(out.action_logits);
            d["cause_probs"] = fmea::python::to_numpy(out.cause_log_probs.exp());
            d["risk"] = fmea::python::to_numpy(out.risk);
            if (s.actor_gru) d["hidden"] = fmea::python::to_numpy(out.hidden);
            return d;
          },
          py::arg("view"), py::arg("features"), py::arg("hidden") = py::none())
      .def(
          "export_torchscript",
          [](PyPolicy& p, const std::string& path) {
            const Use use(p.exclusive, "Policy.export_torchscript");
            policy::export_torchscript(p.trainer->network(), path);
          },
          py::arg("path"))
      .def_property_readonly("shape",
                             [](PyPolicy& p) {
                               const Use use(p.exclusive, "Policy.shape");
                               return fmea::python::shape_dict(p.trainer->network()->shape());
                             })
      .def_property_readonly("config_json",
                             [](PyPolicy& p) {
                               const Use use(p.exclusive, "Policy.config_json");
                               return policy::config_to_json(p.trainer->config()).dump();
                             })
      .def_property_readonly("env_config_json",
                             [](PyPolicy& p) {
                               const Use use(p.exclusive, "Policy.env_config_json");
                               return fmea::env::env_config_to_json(
                                   policy::make_env_config(p.trainer->config()));
                             })
      .def_property_readonly("agent_steps", [](PyPolicy& p) {
        const Use use(p.exclusive, "Policy.agent_steps");
        return p.trainer->agent_steps();
      });
}
