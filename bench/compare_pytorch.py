#!/usr/bin/python3
"""One PPO update of the default FMEA-Net actor-critic in PyTorch versus our C++ update.

The network (policy/src/networks.cpp) and the update (Trainer::update in policy/src/trainer.cpp,
repeated by bench/update_bench.cpp) are rebuilt here layer for layer: the same parameter count is
checked, the same synthetic batch shape (16 worlds x 128 steps x 5 agents = 10,240 samples), the
same 5 epochs of shuffled minibatches of 204 world steps (1020 rows), the same losses, grad-norm
clip and Adam groups. Each measurement is a fresh process (the C++ program, or this script with
--worker), C++ and PyTorch alternate, and the order flips every repetition, so that a drifting
background load hits both alike. The PyTorch process gets the glibc malloc thresholds the C++
program sets with mallopt (--python-malloc default measures without them).

BLAS: a program linking fmea::policy also links Ceres, whose ATLAS libf77blas.so.3 is loaded
before libblas.so.3, so LibTorch's sgemm_ binds to ATLAS there, while in python3 it binds to
libblas.so.3 (OpenBLAS when libopenblas0-openmp is the alternative). --cpp-preload
/usr/lib/x86_64-linux-gnu/openblas-openmp/libblas.so.3 runs the C++ side with OpenBLAS too.

    /usr/bin/python3 bench/compare_pytorch.py [--cpp build/bench/update_bench] [--threads 1,2]
        [--repeats 5] [--json build/compare_pytorch.json]

Needs Debian's python3-torch (scripts/install-deps.sh --bench); run it with /usr/bin/python3,
not a pyenv or venv interpreter that cannot see /usr/lib/python3/dist-packages.
"""
import argparse
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time

WORLDS, STEPS, AGENTS = 16, 128, 5
CHANNELS, VIEW, FEATURES = 9, 9, 15
CAUSES, MODES, EFFECTS, TARGETS, ACTIONS, HIDDEN = 6, 5, 4, 5, 5, 128
CLASSES = CAUSES + 1
# TrainConfig defaults (policy/include/fmea/policy/config.hpp), method fmea-net.
CLIP, VALUE_CLIP, ENTROPY_COEF, VALUE_COEF, CAUSE_COEF = 0.2, 0.2, 0.01, 0.5, 1.0
MAX_GRAD_NORM, ACTOR_LR, CRITIC_LR, EPOCHS, MINIBATCH = 0.5, 3e-4, 1e-3, 5, 1024
MALLOC_TUNABLES = "glibc.malloc.mmap_threshold=33554432:glibc.malloc.trim_threshold=536870912"


# --------------------------------------------------------------------------- PyTorch worker
def worker(args):
    import torch
    from torch import nn
    import torch.nn.functional as F

    SAME_FORM = args.pytorch_form == "same"

    def log_softmax_last(x):
        # networks.cpp's log_softmax_last: a short last dimension reduced as dimension 0 of a
        # transposed copy (the same values; faster in LibTorch 1.13's CPU kernels).
        if not SAME_FORM or x.shape[-1] >= 16:
            return torch.log_softmax(x, -1)
        d = x.shape[-1]
        return torch.log_softmax(x.reshape(-1, d).t().contiguous(), 0).t().view(x.shape)

    def mlp(width, hidden, layers, out):
        mods = []
        for _ in range(layers):
            mods += [nn.Linear(width, hidden), nn.ReLU()]
            width = hidden
        mods.append(nn.Linear(width, out))
        return nn.Sequential(*mods)

    class ActorCritic(nn.Module):
        """networks.cpp's ActorCriticImpl with the default NetworkShape (view >= 8: valid convs)."""

        def __init__(self):
            super().__init__()
            side = (VIEW - 2) // 2 - 2
            self.encoder = nn.Sequential(
                nn.Conv2d(CHANNELS, 32, 3), nn.ReLU(), nn.MaxPool2d(2),
                nn.Conv2d(32, 64, 3), nn.ReLU(), nn.Flatten(),
                nn.Linear(64 * side * side, 128), nn.ReLU())
            x_size = 128 + FEATURES
            self.cause_head = nn.Sequential(nn.Linear(x_size, 64), nn.ReLU(),
                                            nn.Linear(64, TARGETS * CLASSES))
            # The FMEA layer: tables as buffers, never trained.
            self.register_buffer("w_cm", torch.zeros(CAUSES, MODES))
            self.register_buffer("w_me", torch.zeros(MODES, EFFECTS))
            self.register_buffer("severity", torch.zeros(EFFECTS))
            f_size = x_size + TARGETS * (MODES + EFFECTS + 2)
            self.actor = mlp(f_size, HIDDEN, 3, ACTIONS)
            self.critic = mlp(2 * f_size, HIDDEN, 3, 1)
            with torch.no_grad():
                self.actor[-1].weight.mul_(0.01)
                self.actor[-1].bias.zero_()

        def encode(self, view):
            if not SAME_FORM:
                return self.encoder(view)
            # networks.cpp's ActorCriticImpl::encode: the same function, channels-last, the
            # input the floor max-pool would drop not convolved, ReLU after the pool, the 1x1
            # second convolution as one GEMM.
            c1, c2, fc = self.encoder[0], self.encoder[3], self.encoder[6]
            used = 2 * ((VIEW - 2) // 2) + 2
            x = view.contiguous(memory_format=torch.channels_last)[:, :, :used, :used]
            h = torch.relu(F.max_pool2d(c1(x), 2))
            h = torch.relu(F.linear(h.flatten(1), c2.weight.view(c2.weight.shape[0], -1), c2.bias))
            return torch.relu(fc(h))

        def act(self, view, agent):
            z = self.encode(view)
            x = torch.cat([z, agent], 1)
            b = x.shape[0]
            cause_logits = self.cause_head(x).view(b, TARGETS, CLASSES)
            cause_log_probs = log_softmax_last(cause_logits)
            probs = cause_log_probs.exp().detach()  # context_grad = false
            p_c = probs.narrow(-1, 1, CLASSES - 1)
            mode = torch.matmul(p_c, self.w_cm)
            effect = torch.matmul(mode, self.w_me)
            risk = torch.matmul(effect, self.severity)
            confidence = probs.max(-1)[0]
            context = torch.cat([mode, effect, risk.unsqueeze(-1), confidence.unsqueeze(-1)], -1)
            features = torch.cat([x, context.view(b, -1)], 1)
            return self.actor(features), cause_logits, cause_log_probs, features

        def value(self, features, alive, num_agents):
            n = features.shape[0]
            w = n // num_agents
            f = features.view(w, num_agents, -1)
            a = alive.view(w, num_agents, 1).float()
            pooled = (f * a).sum(1) / a.sum(1).clamp_min(1.0)
            if SAME_FORM:  # networks.cpp: the first layer's pooled half once per world
                first, width = self.critic[0], f.shape[2]
                own = F.linear(f.reshape(n, width), first.weight[:, :width], first.bias)
                shared = F.linear(pooled, first.weight[:, width:])
                h = (own.view(w, num_agents, -1) + shared.unsqueeze(1)).view(n, -1)
                for layer in list(self.critic)[1:]:
                    h = layer(h)
                return h.view(n)
            x = torch.cat([f, pooled.unsqueeze(1).expand(w, num_agents, f.shape[2])], 2)
            return self.critic(x.view(n, -1)).view(n)

    def masked_mean(x, mask):
        return (x * mask).sum() / mask.sum().clamp_min(1.0)

    def normalize_masked(x, mask):
        mean = masked_mean(x, mask)
        var = masked_mean((x - mean).pow(2), mask)
        return (x - mean) / (var.sqrt() + 1e-8) * mask

    def clipped_policy_loss(new_lp, old_lp, adv, mask, clip):
        log_ratio = new_lp - old_lp
        ratio = log_ratio.exp()
        loss = -masked_mean(torch.min(ratio * adv, ratio.clamp(1.0 - clip, 1.0 + clip) * adv), mask)
        with torch.no_grad():
            approx_kl = masked_mean((ratio - 1.0) - log_ratio, mask)
            clip_fraction = masked_mean(((ratio - 1.0).abs() > clip).float(), mask)
        return loss, approx_kl, clip_fraction

    def clipped_value_loss(value, old_value, returns, mask, clip):
        clipped = old_value + (value - old_value).clamp(-clip, clip)
        return 0.5 * masked_mean(torch.max((value - returns).pow(2), (clipped - returns).pow(2)),
                                 mask)

    torch.set_num_threads(args.threads)
    # The same calls in the same order as update_bench.cpp's make_batch and make_update.
    torch.manual_seed(args.seed)
    S = WORLDS * STEPS
    batch = dict(
        view=torch.bernoulli(torch.full((S, AGENTS * CHANNELS * VIEW * VIEW), 0.2)),
        feats=torch.rand(S, AGENTS * FEATURES),
        action=torch.randint(0, 5, (S, AGENTS), dtype=torch.int64),
        old_log_prob=math.log(0.2) + 0.05 * torch.randn(S, AGENTS),
        advantage=torch.randn(S, AGENTS),
        returns=torch.randn(S, AGENTS),
        old_value=0.1 * torch.randn(S, AGENTS),
        alive=torch.bernoulli(torch.full((S, AGENTS), 0.95)),
        labels=torch.randint(0, CLASSES, (S, AGENTS * TARGETS), dtype=torch.int64))
    batch["view_nhwc"] = (batch["view"].view(S * AGENTS, CHANNELS, VIEW, VIEW)
                          .permute(0, 2, 3, 1).contiguous().view(S, -1))
    net = ActorCritic()
    # Row-stochastic tables and severities: values do not change the cost, only their shape.
    with torch.no_grad():
        net.w_cm.copy_(torch.softmax(torch.randn(CAUSES, MODES), 1))
        net.w_me.copy_(torch.softmax(torch.randn(MODES, EFFECTS), 1))
        net.severity.copy_(torch.rand(EFFECTS))
    actor_params = [p for k, p in net.named_parameters() if not k.startswith("critic")]
    critic_params = [p for k, p in net.named_parameters() if k.startswith("critic")]
    optimizer = torch.optim.Adam([{"params": actor_params, "lr": ACTOR_LR},
                                  {"params": critic_params, "lr": CRITIC_LR}], lr=ACTOR_LR)
    parameters = sum(p.numel() for p in net.parameters())
    samples = batch["alive"].numel()

    def step(advantage, idx):
        n = idx.shape[0] * AGENTS
        if SAME_FORM:  # kept channels-last, as Trainer::update keeps them
            view = batch["view_nhwc"].index_select(0, idx).view(n, VIEW, VIEW, CHANNELS).permute(
                0, 3, 1, 2)
        else:
            view = batch["view"].index_select(0, idx).view(n, CHANNELS, VIEW, VIEW)
        feats = batch["feats"].index_select(0, idx).view(n, FEATURES)
        act = batch["action"].index_select(0, idx).view(n)
        old_lp = batch["old_log_prob"].index_select(0, idx).view(n)
        adv = advantage.index_select(0, idx).view(n)
        ret = batch["returns"].index_select(0, idx).view(n)
        old_v = batch["old_value"].index_select(0, idx).view(n)
        mask = batch["alive"].index_select(0, idx).view(n)
        labels = batch["labels"].index_select(0, idx).view(n, TARGETS)

        action_logits, cause_logits, cause_log_probs, features = net.act(view, feats)
        logp_all = log_softmax_last(action_logits)
        new_lp = logp_all.gather(1, act.unsqueeze(1)).squeeze(1)
        entropy = -(logp_all.exp() * logp_all).sum(1)
        p_loss, approx_kl, clip_fraction = clipped_policy_loss(new_lp, old_lp, adv, mask, CLIP)
        value = net.value(features, mask, AGENTS)
        v_loss = clipped_value_loss(value, old_v, ret, mask, VALUE_CLIP)
        if SAME_FORM:
            ce = -cause_log_probs.gather(2, labels.unsqueeze(2)).squeeze(2).mean(1)
        else:
            ce = F.cross_entropy(cause_logits.reshape(-1, CLASSES), labels.reshape(-1),
                                 reduction="none").view(n, TARGETS).mean(1)
        cause_loss = masked_mean(ce, mask)
        ent_mean = masked_mean(entropy, mask)
        loss = VALUE_COEF * v_loss + CAUSE_COEF * cause_loss + p_loss - ENTROPY_COEF * ent_mean
        optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(net.parameters(), MAX_GRAD_NORM)
        optimizer.step()
        with torch.no_grad():
            sink = (p_loss.item() + v_loss.item() + ent_mean.item() + cause_loss.item()
                    + approx_kl.item() + clip_fraction.item())
            pred = cause_logits.argmax(-1)
            sink += masked_mean((pred == labels).float().mean(1), mask).item()
        return sink

    spb = MINIBATCH // AGENTS

    def normalized_advantage():
        return normalize_masked(batch["advantage"].view(-1), batch["alive"].reshape(-1)).view(
            S, AGENTS)

    def update(gen):
        advantage = normalized_advantage()
        minibatches = 0
        for _ in range(EPOCHS):
            order = torch.randperm(S, generator=gen)
            for start in range(0, S, spb):
                step(advantage, order[start:start + spb])
                minibatches += 1
        return minibatches

    adv = normalized_advantage()
    step(adv, torch.arange(spb))
    step(adv, torch.arange(S % spb if S % spb else spb))
    gen = torch.Generator().manual_seed(args.seed)
    seconds = []
    for _ in range(args.updates):
        t0 = time.perf_counter()
        minibatches = update(gen)
        seconds.append(time.perf_counter() - t0)
    print(json.dumps(dict(
        impl="pytorch", torch_version=torch.__version__, python=platform.python_version(),
        threads=args.threads, parameters=parameters, samples=samples, epochs=EPOCHS,
        minibatches=minibatches, minibatch_rows=spb * AGENTS, seconds=seconds,
        samples_per_second=[samples / s for s in seconds],
        malloc_tunables=os.environ.get("GLIBC_TUNABLES", ""))))


# --------------------------------------------------------------------------- driver
def run(cmd, env=None):
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env).stdout
    return json.loads(out.strip().splitlines()[-1])


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cpp", default="build/bench/update_bench", help="the C++ update_bench")
    p.add_argument("--threads", default="1,2", help="comma-separated thread counts")
    p.add_argument("--repeats", type=int, default=5, help="measurements per side and thread count")
    p.add_argument("--updates", type=int, default=1, help="timed updates per measurement")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--python-malloc", choices=["matched", "default"], default="matched",
                   help="matched: the C++ program's mallopt thresholds via GLIBC_TUNABLES")
    p.add_argument("--cpp-preload", default="", help="LD_PRELOAD for the C++ program only")
    p.add_argument("--json", default="build/compare_pytorch.json", help="result file")
    p.add_argument("--pytorch-form", choices=["plain", "same"], default="plain",
                   help="plain: the update as one writes it in PyTorch (nn.Sequential encoder, "
                        "F.cross_entropy, ...); same: the C++ trainer's formulation of the same "
                        "function (channels-last encoder, split critic layer, transposed "
                        "softmax); both use torch.optim.Adam")
    p.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--threads-worker", type=int, dest="worker_threads", help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.worker:
        args.threads = args.worker_threads
        return worker(args)

    if not os.access(args.cpp, os.X_OK):
        sys.exit(f"compare_pytorch: no C++ program at {args.cpp}; build it with "
                 "'cmake --build build --target update_bench' or pass --cpp PATH")
    env = dict(os.environ)
    if args.python_malloc == "matched":
        env["GLIBC_TUNABLES"] = MALLOC_TUNABLES
    cpp_env = None
    if args.cpp_preload:
        cpp_env = dict(os.environ, LD_PRELOAD=args.cpp_preload)
    threads = [int(t) for t in args.threads.split(",")]
    runs = []
    for t in threads:
        for r in range(args.repeats):
            cpp = [args.cpp, "--threads", str(t), "--updates", str(args.updates),
                   "--seed", str(args.seed)]
            py = [sys.executable, os.path.abspath(__file__), "--worker", "--threads-worker", str(t),
                  "--updates", str(args.updates), "--seed", str(args.seed),
                  "--pytorch-form", args.pytorch_form]
            order = [("cpp", cpp, cpp_env), ("pytorch", py, env)]
            if r % 2:
                order.reverse()
            for name, cmd, e in order:
                res = run(cmd, e)
                res["repeat"] = r
                runs.append(res)
                print(f"threads {t} repeat {r} {name:8s} "
                      f"{statistics.median(res['samples_per_second']):9.0f} samples/s", flush=True)

    counts = {(x["impl"], x["parameters"]) for x in runs}
    cpp_params = {c for i, c in counts if i == "libtorch-cpp"}
    py_params = {c for i, c in counts if i == "pytorch"}
    if cpp_params != py_params or len(cpp_params) != 1:
        sys.exit(f"compare_pytorch: parameter counts differ: C++ {cpp_params}, PyTorch {py_params}")

    summary = []
    print(f"\nparameters: {cpp_params.pop()} (equal in both); batch {runs[0]['samples']} samples, "
          f"{runs[0]['minibatches']} minibatches of up to {runs[0]['minibatch_rows']} rows per update")
    print(f"{'threads':>7} {'C++ samples/s':>14} {'PyTorch samples/s':>18} {'ratio C++/PyTorch':>18}")
    for t in threads:
        def rates(impl):
            return [statistics.median(x["samples_per_second"]) for x in runs
                    if x["threads"] == t and x["impl"] == impl]
        c, py = rates("libtorch-cpp"), rates("pytorch")
        pair_ratios = [a / b for a, b in zip(c, py)]
        row = dict(threads=t, cpp_median=statistics.median(c), pytorch_median=statistics.median(py),
                   ratio_of_medians=statistics.median(c) / statistics.median(py),
                   median_pair_ratio=statistics.median(pair_ratios),
                   cpp_samples_per_second=c, pytorch_samples_per_second=py)
        summary.append(row)
        print(f"{t:>7} {row['cpp_median']:>14.0f} {row['pytorch_median']:>18.0f} "
              f"{row['ratio_of_medians']:>18.3f}   (median of paired ratios "
              f"{row['median_pair_ratio']:.3f})")
    loadavg = os.getloadavg()
    print(f"load average at the end: {loadavg[0]:.2f} {loadavg[1]:.2f} {loadavg[2]:.2f} "
          f"on {os.cpu_count()} cores")
    result = dict(machine=runs[0].get("machine", platform.node()), cpus=os.cpu_count(),
                  loadavg_end=loadavg, python_malloc=args.python_malloc,
                  cpp_preload=args.cpp_preload, pytorch_form=args.pytorch_form,
                  repeats=args.repeats,
                  updates=args.updates, summary=summary, runs=runs)
    os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
    with open(args.json, "w") as f:
        json.dump(result, f, indent=2)
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
