#!/usr/bin/env python3
"""A short PPO loop in PyTorch on fmeanet.VecEnv (parameter-shared actor-critic, CleanRL style).

  PYTHONPATH=build/python python3 examples/python/ppo_vec_env.py [--iterations 20]

Needs PyTorch (Debian's python3-torch; scripts/install-deps.sh --python-examples); without it,
it says so and exits 0. The rollout reads the VecEnv's buffers, which are zero-copy NumPy views
of the C++ buffers, straight into preallocated torch tensors (one copy per step, no per-agent
Python objects). Every agent is one sample of a shared policy over its view and features; the
value is per agent too (not the centralized critic of fmeanet-learn: this is a tour of the
binding, not the paper's learner). Logged per iteration: charts/episodic_return (normalized
coverage return of the episodes that ended), charts/cost (mean true risk per agent-step),
losses/approx_kl.
"""
import argparse
import sys

import numpy as np

import fmeanet

try:
    import torch
    from torch import nn
except ImportError:
    print("ppo_vec_env: skipped, PyTorch is not installed (apt-get install python3-torch, or "
          "scripts/install-deps.sh --python-examples)")
    sys.exit(0)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--iterations", type=int, default=20)
    p.add_argument("--num-envs", type=int, default=16)
    p.add_argument("--steps", type=int, default=64, help="rollout length per iteration")
    p.add_argument("--seed", type=int, default=1)
    a = p.parse_args()
    torch.manual_seed(a.seed)
    torch.set_num_threads(2)
    gamma, lam, clip, epochs, minibatches, lr = 0.99, 0.95, 0.2, 4, 4, 3e-4

    env = fmeanet.VecEnv({"width": 12, "height": 12, "num_agents": 3, "t_max": 200,
                          "normalize_reward": True}, a.num_envs, a.seed)
    layout = env.layout
    b, n = env.num_envs, env.num_agents
    obs_size = layout["channels"] * layout["view"] ** 2 + layout["features"]
    rows = b * n

    model = nn.Sequential(nn.Linear(obs_size, 128), nn.Tanh(), nn.Linear(128, 128), nn.Tanh())
    actor, critic = nn.Linear(128, 5), nn.Linear(128, 1)
    params = list(model.parameters()) + list(actor.parameters()) + list(critic.parameters())
    optimizer = torch.optim.Adam(params, lr=lr, eps=1e-5)

    # Rollout storage; obs_np is a NumPy view of obs_t, so np.copyto fills the tensor.
    obs_t = torch.zeros(a.steps + 1, rows, obs_size)
    obs_np = obs_t.numpy()
    actions_t = torch.zeros(a.steps, rows, dtype=torch.int64)
    logp_t, values_t = torch.zeros(a.steps, rows), torch.zeros(a.steps + 1, rows)
    rewards_t, dones_t = torch.zeros(a.steps, rows), torch.zeros(a.steps, rows)
    view_size = obs_size - layout["features"]

    def read_obs(t):
        np.copyto(obs_np[t, :, :view_size], env.observations.reshape(rows, view_size))
        np.copyto(obs_np[t, :, view_size:], env.features.reshape(rows, -1))

    read_obs(0)
    for it in range(a.iterations):
        returns, costs = [], 0.0
        with torch.no_grad():
            for t in range(a.steps):
                h = model(obs_t[t])
                dist = torch.distributions.Categorical(logits=actor(h))
                act = dist.sample()
                actions_t[t], logp_t[t], values_t[t] = act, dist.log_prob(act), critic(h)[:, 0]
                env.step(act.numpy().astype(np.int32))
                rewards_t[t] = torch.from_numpy(env.rewards.reshape(rows).copy())
                dones_t[t] = torch.from_numpy(np.repeat(env.done, n))
                costs += float(env.costs.mean())
                returns += [s.episode_return for s in env.finished_episodes()]
                read_obs(t + 1)
            values_t[a.steps] = critic(model(obs_t[a.steps]))[:, 0]
            # GAE (a truncated episode is treated as terminal: a tour, not the full learner)
            adv = torch.zeros(a.steps, rows)
            last = torch.zeros(rows)
            for t in reversed(range(a.steps)):
                live = 1.0 - dones_t[t]
                delta = rewards_t[t] + gamma * values_t[t + 1] * live - values_t[t]
                last = delta + gamma * lam * live * last
                adv[t] = last
            ret = adv + values_t[:-1]

        flat = lambda x: x.reshape(a.steps * rows, *x.shape[2:])  # noqa: E731
        obs, act, logp, adv_f, ret_f = (flat(obs_t[:-1]), flat(actions_t), flat(logp_t),
                                        flat(adv), flat(ret))
        size = obs.shape[0] // minibatches
        for _ in range(epochs):
            for idx in torch.randperm(obs.shape[0]).split(size):
                h = model(obs[idx])
                dist = torch.distributions.Categorical(logits=actor(h))
                new_logp = dist.log_prob(act[idx])
                ratio = (new_logp - logp[idx]).exp()
                mb_adv = (adv_f[idx] - adv_f[idx].mean()) / (adv_f[idx].std() + 1e-8)
                pg = -torch.min(ratio * mb_adv, ratio.clamp(1 - clip, 1 + clip) * mb_adv).mean()
                v = ((critic(h)[:, 0] - ret_f[idx]) ** 2).mean()
                loss = pg + 0.5 * v - 0.01 * dist.entropy().mean()
                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(params, 0.5)
                optimizer.step()
                approx_kl = float(((ratio - 1) - (new_logp - logp[idx])).mean())
        ep = f"{np.mean(returns):.3f} over {len(returns)}" if returns else "n/a"
        print(f"iteration {it + 1}: charts/episodic_return {ep}, charts/cost "
              f"{costs / a.steps:.4f}, losses/approx_kl {approx_kl:.4f}", flush=True)


if __name__ == "__main__":
    main()
