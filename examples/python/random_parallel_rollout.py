#!/usr/bin/env python3
"""A random rollout through the PettingZoo-style API: fmeanet.env.parallel_env.

  PYTHONPATH=build/python python3 examples/python/random_parallel_rollout.py [--episodes 3]

Prints each episode's team return, summed cost (infos[agent]["cost"], safety-gymnasium's
convention), violations and the agents that aborted mid-episode, then the last map.
"""
import argparse

from fmeanet.env import parallel_env


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=3)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()

    env = parallel_env(render_mode="ansi", width=12, height=12, num_agents=4, t_max=150)
    observations, infos = env.reset(seed=a.seed)
    for episode in range(a.episodes):
        if episode > 0:
            observations, infos = env.reset()
        team_return, cost, violations, aborted, steps = 0.0, 0.0, 0, [], 0
        while env.agents:
            actions = {agent: env.action_space(agent).sample() for agent in env.agents}
            observations, rewards, terminations, truncations, infos = env.step(actions)
            steps += 1
            team_return += next(iter(rewards.values()))
            for agent, info in infos.items():
                cost += info["cost"]
                violations += info["violation"]
                if terminations[agent] and not info["alive"]:
                    aborted.append(f"{agent}@t={steps}")
        print(f"episode {episode}: {steps} steps, team return {team_return:.0f} cells, "
              f"cost {cost:.2f}, violations {violations}, aborted: {', '.join(aborted) or 'none'}")
    print(env.render())


if __name__ == "__main__":
    main()
