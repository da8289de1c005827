#include "fmea/policy/export.hpp"

#include "fmea/semantics/json_io.hpp"

#include <torch/nn/modules/activation.h>
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/modules/pooling.h>
#include <torch/script.h>

#include <sstream>
#include <stdexcept>

namespace fmea::policy {
namespace {

namespace nn = torch::nn;

// The submodules of the actor path (critics are not exported), in forward order.
std::vector<std::string> actor_modules(const NetworkShape& s) {
  std::vector<std::string> names{"encoder", "cause_head"};
  if (s.actor_gru) {
    names.insert(names.end(), {"actor_in", "actor_gru", "actor"});
  } else if (s.actor_heads == 1) {
    names.push_back("actor");
  } else {
    for (int i = 0; i < s.actor_heads; ++i) names.push_back("actor" + std::to_string(i));
  }
  return names;
}

std::shared_ptr<nn::Module> child(ActorCritic& net, const std::string& name) {
  for (const auto& item : net->named_children()) {
    if (item.key() == name) return item.value();
  }
  throw std::logic_error("export: the network has no module '" + name + "'");
}

// A parameter's attribute name in the script module: "encoder.0.weight" -> "encoder_0_weight".
std::string attribute(const std::string& path) {
  std::string a = path;
  for (char& c : a) {
    if (c == '.') c = '_';
  }
  return a;
}

std::string pair(torch::ExpandingArray<2> a) {
  return "[" + std::to_string((*a)[0]) + ", " + std::to_string((*a)[1]) + "]";
}

// `out = <the Sequential `name` applied to `in`>`, one line per layer, following its modules.
void emit_sequential(std::ostream& code, ActorCritic& net, const std::string& name,
                     const std::string& in, const std::string& out) {
  auto seq = std::dynamic_pointer_cast<nn::SequentialImpl>(child(net, name));
  if (!seq) throw std::logic_error("export: '" + name + "' is not a Sequential");
  std::string h = in;
  std::size_t i = 0;
  for (const auto& m : seq->children()) {
    const std::string p = "self." + name + "_" + std::to_string(i);
    std::string expr;
    if (auto* conv = dynamic_cast<nn::Conv2dImpl*>(m.get())) {
      const auto& o = conv->options;
      const auto* padding = c10::get_if<torch::ExpandingArray<2>>(&o.padding());
      if (!padding) throw std::logic_error("export: " + name + " uses a padding mode");
      expr = "torch.conv2d(" + h + ", " + p + "_weight, " + p + "_bias, " + pair(o.stride()) +
             ", " + pair(*padding) + ")";
    } else if (auto* pool = dynamic_cast<nn::MaxPool2dImpl*>(m.get())) {
      const auto& o = pool->options;
      expr = "torch.max_pool2d(" + h + ", " + pair(o.kernel_size()) + ", " + pair(o.stride()) +
             ")";
    } else if (auto* linear = dynamic_cast<nn::LinearImpl*>(m.get())) {
      expr = "torch.linear(" + h + ", " + p + "_weight, " + p + "_bias)";
      (void)linear;
    } else if (dynamic_cast<nn::ReLUImpl*>(m.get())) {
      expr = "torch.relu(" + h + ")";
    } else if (dynamic_cast<nn::FlattenImpl*>(m.get())) {
      expr = "torch.flatten(" + h + ", 1)";
    } else {
      throw std::logic_error("export: " + name + "." + std::to_string(i) + " is a " + m->name() +
                             ", which the exporter does not know");
    }
    code << "        " << out << " = " << expr << "\n";
    h = out;
    ++i;
  }
}

}  // namespace

std::string actor_script_source(ActorCritic& net) {
  const NetworkShape& s = net->shape();
  std::ostringstream code;
  const std::string t = std::to_string(s.num_targets), k1 = std::to_string(s.num_causes + 1);
  if (s.actor_gru) {
    code << "def forward(self, view: Tensor, features: Tensor, hidden: Tensor)"
            " -> Tuple[Tensor, Tensor, Tensor, Tensor]:\n";
  } else {
    code << "def forward(self, view: Tensor, features: Tensor)"
            " -> Tuple[Tensor, Tensor, Tensor]:\n";
  }
  code << "        b = view.size(0)\n";
  emit_sequential(code, net, "encoder", "view", "z");
  if (s.view_centre) {
    const int r0 = s.view_size / 2 - 1;
    const std::string a = std::to_string(r0), e = std::to_string(r0 + 3);
    code << "        centre = torch.flatten(view[:, :, " << a << ":" << e << ", " << a << ":" << e
         << "], 1)\n";
    code << "        x = torch.cat([z, centre, features], 1)\n";
  } else {
    code << "        x = torch.cat([z, features], 1)\n";
  }
  emit_sequential(code, net, "cause_head", "x", "c");
  code << "        probs = torch.softmax(c.view(b, " << t << ", " << k1 << "), -1)\n";
  code << "        confidence = torch.amax(probs, -1)\n";
  if (s.use_tables) {
    code << "        modes = torch.matmul(probs[:, :, 1:], self.fmea_w_cm)\n"
            "        effects = torch.matmul(modes, self.fmea_w_me)\n"
            "        risk = torch.matmul(effects, self.fmea_severity)\n"
            "        context = torch.cat([modes, effects, risk.unsqueeze(-1), "
            "confidence.unsqueeze(-1)], -1)\n";
  } else {
    code << "        risk = 1.0 - probs[:, :, 0]\n"
            "        context = torch.cat([probs, confidence.unsqueeze(-1)], -1)\n";
  }
  code << (s.use_context ? "        f = torch.cat([x, context.reshape(b, -1)], 1)\n"
                         : "        f = x\n");
  if (s.actor_gru) {
    emit_sequential(code, net, "actor_in", "f", "a");
    code << "        hidden = torch.gru_cell(a, hidden, self.actor_gru_weight_ih, "
            "self.actor_gru_weight_hh, self.actor_gru_bias_ih, self.actor_gru_bias_hh)\n";
    emit_sequential(code, net, "actor", "hidden", "logits");
    code << "        return logits, probs, risk, hidden\n";
  } else if (s.actor_heads == 1) {
    emit_sequential(code, net, "actor", "f", "logits");
    code << "        return logits, probs, risk\n";
  } else {
    const std::string n = std::to_string(s.actor_heads);
    code << "        per_agent = f.view(b // " << n << ", " << n << ", f.size(1))\n";
    std::string heads;
    for (int i = 0; i < s.actor_heads; ++i) {
      const std::string name = "actor" + std::to_string(i), out = "head" + std::to_string(i);
      code << "        " << out << " = per_agent[:, " << i << "]\n";
      emit_sequential(code, net, name, out, out);
      heads += (i ? ", " : "") + out;
    }
    code << "        logits = torch.stack([" << heads << "], 1).view(b, -1)\n";
    code << "        return logits, probs, risk\n";
  }
  return code.str();
}

torch::jit::Module actor_script(ActorCritic& net) {
  const NetworkShape& s = net->shape();
  torch::jit::Module m("fmeanet.FmeaNetActor");
  torch::NoGradGuard no_grad;
  for (const std::string& name : actor_modules(s)) {
    for (const auto& p : child(net, name)->named_parameters()) {
      m.register_parameter(attribute(name + "." + p.key()), p.value().detach().clone(), false);
    }
  }
  if (s.use_tables) {
    m.register_buffer("fmea_w_cm", net->fmea->w_cm.detach().clone());
    m.register_buffer("fmea_w_me", net->fmea->w_me.detach().clone());
    m.register_buffer("fmea_severity", net->fmea->severity.detach().clone());
  }
  m.define(actor_script_source(net));
  m.eval();
  return m;
}

void export_torchscript(ActorCritic& net, const std::string& path) {
  std::ostringstream bytes;
  actor_script(net).save(bytes);
  semantics::write_file_atomic(path, bytes.str());
}

}  // namespace fmea::policy
