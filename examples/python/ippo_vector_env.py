#!/usr/bin/python3
"""IPPO in PyTorch on fmeanet.env.vector_env, CleanRL style, in one file.

  PYTHONPATH=build/python python3 examples/python/ippo_vector_env.py [--agent-steps 1000000]
      [--out ippo] [--seed 1] [--cost-weight 0.0]

Every agent is a sample of one shared actor and one shared critic (independent PPO with parameter
sharing) over its own view and features; nothing is centralized. The loop uses what vector_env
gives: `infos["acting"]` masks the padded rows of agents that already left (their actions,
rewards and values are not learned from), terminations and truncations are per agent (an abort
is terminal), and a truncated episode is bootstrapped from `infos["final_obs"]` (same-step
auto-reset). The reward is the env's team coverage reward minus `--cost-weight` times the agent's
cost (0: task only, as the C++ task-only baseline). The world is fmeanet reproduce's quick
setting: 10x10, 3 agents, medium density, regions layout, T_max 200.

Writes OUT/ippo.csv (one row per iteration: agent-steps, the safe coverage, true risk and
violations of the episodes that ended, losses) and prints a progress line with rate and ETA.
After training, the policy (sampled actions, frozen) plays `--eval-episodes` new episodes of the
same world (episode seeds from --seed + 1000) and OUT/eval.json gets their mean safe coverage,
true risk and violations with standard deviations.
Needs PyTorch (Debian's python3-torch; scripts/install-deps.sh --python-examples); without it,
it says so and exits 0.
"""
import argparse
import csv
import json
import os
import sys
import time

import numpy as np

from fmeanet.env import vector_env

try:
    import torch
    from torch import nn
except ImportError:
    print("ippo_vector_env: skipped, PyTorch is not installed (apt-get install python3-torch, or "
          "scripts/install-deps.sh --python-examples)")
    sys.exit(0)


class Net(nn.Module):
    """The encoder of fmeanet's actor (CNN on the view, the view's 3x3 centre, the features),
    then an actor or a critic head."""

    def __init__(self, channels, view, features, outputs, hidden=128):
        super().__init__()
        pad = 0 if view >= 8 else 1
        side = ((view - 2 + 2 * pad) // 2) - 2 + 2 * pad
        self.cnn = nn.Sequential(
            nn.Conv2d(channels, 32, 3, padding=pad), nn.ReLU(), nn.MaxPool2d(2),
            nn.Conv2d(32, 64, 3, padding=pad), nn.ReLU(), nn.Flatten(),
            nn.Linear(64 * side * side, 128), nn.ReLU())
        self.r = view // 2
        width = 128 + 9 * channels + features
        self.head = nn.Sequential(nn.Linear(width, hidden), nn.ReLU(), nn.Linear(hidden, hidden),
                                  nn.ReLU(), nn.Linear(hidden, outputs))

    def forward(self, view, features):
        r = self.r
        centre = view[:, :, r - 1:r + 2, r - 1:r + 2].flatten(1)
        return self.head(torch.cat([self.cnn(view), centre, features], 1))


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--agent-steps", type=int, default=1_000_000)
    p.add_argument("--num-envs", type=int, default=16)
    p.add_argument("--steps", type=int, default=64, help="rollout length per iteration")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--cost-weight", type=float, default=0.0)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--eval-episodes", type=int, default=50)
    p.add_argument("--out", default="ippo")
    a = p.parse_args()
    torch.manual_seed(a.seed)
    torch.set_num_threads(a.threads)
    gamma, lam, clip, epochs, minibatches, lr, entropy = 0.99, 0.95, 0.2, 4, 4, 5e-4, 0.01

    env = vector_env(a.num_envs, width=10, height=10, num_agents=3, t_max=200,
                     normalize_reward=True)
    b, n = env.num_envs, env.num_agents
    layout = env.vec_env.layout
    c, v, f = layout["channels"], layout["view"], layout["features"]
    rows, t_len = b * n, a.steps
    actor, critic = Net(c, v, f, 5), Net(c, v, f, 1)
    params = list(actor.parameters()) + list(critic.parameters())
    optimizer = torch.optim.Adam(params, lr=lr, eps=1e-5)
    with torch.no_grad():
        actor.head[-1].weight.mul_(0.01)

    view_t = torch.zeros(t_len + 1, rows, c, v, v)
    feat_t = torch.zeros(t_len + 1, rows, f)
    view_np, feat_np = view_t.numpy(), feat_t.numpy()  # the env's views are copied into these
    act_t = torch.zeros(t_len, rows, dtype=torch.int64)
    logp_t, val_t = torch.zeros(t_len, rows), torch.zeros(t_len + 1, rows)
    rew_t, mask_t = torch.zeros(t_len, rows), torch.zeros(t_len, rows)
    term_t, end_t = torch.zeros(t_len, rows), torch.zeros(t_len, rows)
    boot_t = torch.zeros(t_len, rows)  # value of the final observation of truncated agents

    obs, infos = env.reset(seed=a.seed)
    iterations = -(-a.agent_steps // (t_len * rows))
    os.makedirs(a.out, exist_ok=True)
    log_path = os.path.join(a.out, "ippo.csv")
    log = open(log_path, "w", newline="")
    writer = csv.writer(log)
    writer.writerow(["iteration", "agent_steps", "episodes", "safe_coverage", "true_risk",
                     "violations", "policy_loss", "value_loss", "entropy", "approx_kl"])
    start = time.time()
    for it in range(iterations):
        frac = 1.0 - it / iterations
        for g in optimizer.param_groups:
            g["lr"] = lr * frac
        episodes = []
        with torch.no_grad():
            for t in range(t_len):
                np.copyto(view_np[t], obs["view"].reshape(rows, c, v, v))
                np.copyto(feat_np[t], obs["features"].reshape(rows, f))
                dist = torch.distributions.Categorical(logits=actor(view_t[t], feat_t[t]))
                action = dist.sample()
                act_t[t], logp_t[t] = action, dist.log_prob(action)
                val_t[t] = critic(view_t[t], feat_t[t])[:, 0]
                obs, rewards, terms, truncs, infos = env.step(action.view(b, n).numpy())
                acting = torch.from_numpy(infos["acting"].reshape(rows).copy()).float()
                reward = rewards.reshape(rows) - a.cost_weight * infos["cost"].reshape(rows)
                rew_t[t] = torch.from_numpy(reward.astype(np.float32)) * acting
                mask_t[t] = acting
                term = torch.from_numpy(terms.reshape(rows).copy()).float()
                trunc = torch.from_numpy(truncs.reshape(rows).copy()).float()
                term_t[t], end_t[t] = term, torch.maximum(term, trunc)
                boot_t[t] = 0.0
                if "final_obs" in infos:
                    for e in np.flatnonzero(infos["_final_obs"]):
                        final = infos["final_obs"][e]
                        values = critic(torch.tensor(final["view"]),
                                        torch.tensor(final["features"]))[:, 0]
                        boot_t[t, e * n:(e + 1) * n] = values * trunc[e * n:(e + 1) * n]
                        episodes.append(infos["final_info"]["episode"][e])
            np.copyto(view_np[t_len], obs["view"].reshape(rows, c, v, v))
            np.copyto(feat_np[t_len], obs["features"].reshape(rows, f))
            val_t[t_len] = critic(view_t[t_len], feat_t[t_len])[:, 0]
            # GAE per agent row: an ended agent's next value is 0 (terminated) or the value of
            # its final observation (truncated); the row's next step then belongs to a new
            # episode (or is padding), so the recursion restarts.
            adv = torch.zeros(t_len, rows)
            last = torch.zeros(rows)
            for t in reversed(range(t_len)):
                going = 1.0 - end_t[t]
                next_value = val_t[t + 1] * going + boot_t[t]
                delta = rew_t[t] + gamma * next_value - val_t[t]
                last = delta + gamma * lam * going * last
                adv[t] = last * mask_t[t]
            ret = adv + val_t[:-1]

        keep = mask_t.reshape(-1) > 0
        flat = lambda x: x.reshape(t_len * rows, *x.shape[2:])[keep]  # noqa: E731
        views, feats, acts, logps, advs, rets = (flat(view_t[:-1]), flat(feat_t[:-1]),
                                                 flat(act_t), flat(logp_t), flat(adv), flat(ret))
        for _ in range(epochs):
            for idx in torch.randperm(views.shape[0]).chunk(minibatches):
                dist = torch.distributions.Categorical(logits=actor(views[idx], feats[idx]))
                new_logp = dist.log_prob(acts[idx])
                ratio = (new_logp - logps[idx]).exp()
                mb_adv = (advs[idx] - advs[idx].mean()) / (advs[idx].std() + 1e-8)
                pg = -torch.min(ratio * mb_adv, ratio.clamp(1 - clip, 1 + clip) * mb_adv).mean()
                vl = ((critic(views[idx], feats[idx])[:, 0] - rets[idx]) ** 2).mean()
                ent = dist.entropy().mean()
                loss = pg + 0.5 * vl - entropy * ent
                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(params, 0.5)
                optimizer.step()
                approx_kl = float(((ratio - 1) - (new_logp - logps[idx])).mean())
        done_steps = (it + 1) * t_len * rows
        cov = np.mean([e.safe_coverage for e in episodes]) if episodes else float("nan")
        risk = np.mean([e.j_risk for e in episodes]) if episodes else float("nan")
        viol = np.mean([e.violations for e in episodes]) if episodes else float("nan")
        writer.writerow([it + 1, done_steps, len(episodes), cov, risk, viol, float(pg),
                         float(vl), float(ent), approx_kl])
        log.flush()
        rate = done_steps / (time.time() - start)
        eta = (iterations * t_len * rows - done_steps) / rate
        print(f"iteration {it + 1}/{iterations}: {done_steps:,} agent-steps, {rate:,.0f}/s, ETA "
              f"{eta / 60:.1f} min | {len(episodes)} episodes: safe coverage {100 * cov:.1f}%, "
              f"true risk {risk:.2f}, violations {viol:.1f}", flush=True)
    log.close()
    print(f"wrote {log_path}")
    evaluate(actor, a, c, v, f)


def evaluate(actor, a, c, v, f):
    """The frozen policy on new episodes of the training world: one vector_env world per
    episode, played to its end (no auto-reset reaches the statistics)."""
    envs = vector_env(a.eval_episodes, width=10, height=10, num_agents=3, t_max=200,
                      normalize_reward=True)
    obs, _ = envs.reset(seed=a.seed + 1000)
    n, rows = envs.num_agents, a.eval_episodes * envs.num_agents
    stats = [None] * a.eval_episodes
    with torch.no_grad():
        while any(s is None for s in stats):
            logits = actor(torch.tensor(obs["view"].reshape(rows, c, v, v)),
                           torch.tensor(obs["features"].reshape(rows, f)))
            action = torch.distributions.Categorical(logits=logits).sample()
            obs, _, _, _, infos = envs.step(action.view(-1, n).numpy())
            if "final_obs" in infos:
                for e in np.flatnonzero(infos["_final_obs"]):
                    if stats[e] is None:
                        stats[e] = infos["final_info"]["episode"][e]
    result = {"episodes": a.eval_episodes, "seed": a.seed}
    for key, scale in [("safe_coverage", 100.0), ("j_risk", 1.0), ("violations", 1.0)]:
        values = np.array([getattr(s, key) * scale for s in stats], dtype=float)
        result[key] = {"mean": float(values.mean()), "std": float(values.std(ddof=1))}
    path = os.path.join(a.out, "eval.json")
    with open(path, "w") as out:
        json.dump(result, out, indent=2)
    print(f"evaluation, {a.eval_episodes} new episodes: safe coverage "
          f"{result['safe_coverage']['mean']:.1f}% (std {result['safe_coverage']['std']:.1f}), "
          f"true risk {result['j_risk']['mean']:.2f}, violations "
          f"{result['violations']['mean']:.1f}; wrote {path}")


if __name__ == "__main__":
    main()
