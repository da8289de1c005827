#!/usr/bin/python3
"""Train a policy with `fmeanet train`, load it in Python and record one episode as a GIF.

  python3 examples/python/watch_policy.py [--steps 20000] [--out watch]
      [--fmeanet build/cli/fmeanet]

Writes OUT/episode.gif (one frame per step: the map, covered cells and the agents' trails, from
render_mode="rgb_array") and prints the episode's safe coverage and true risk. Needs python3-pil
for the GIF (without it the frames are counted and the GIF skipped).
"""
import argparse
import os
import subprocess

from fmeanet.env import parallel_env
import fmeanet.policy

p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
p.add_argument("--steps", type=int, default=20000, help="agent-steps of training")
p.add_argument("--out", default="watch", help="folder for the run and the GIF")
p.add_argument("--fmeanet", default="fmeanet", help="the fmeanet command")
a = p.parse_args()

small = ["--set", "width=10", "--set", "height=10", "--set", "num_agents=3", "--set", "r_obs=2"]
subprocess.run([a.fmeanet, "train", "--steps", str(a.steps), "--out", f"{a.out}/run"] + small,
               check=True, stdout=subprocess.DEVNULL)
policy = fmeanet.policy.load(f"{a.out}/run/checkpoint")
env = parallel_env(config=policy.env_config, render_mode="rgb_array")
observations, _ = env.reset(seed=1)
frames = [env.render()]
while env.agents:
    live = {agent: observations[agent] for agent in env.agents}  # step returns the leavers too
    observations, *_ = env.step(policy.act(live))
    frames.append(env.render())
stats = env.world.stats()
print(f"{len(frames)} frames; safe coverage {100 * stats.safe_coverage:.1f}%, "
      f"true risk {stats.j_risk:.2f}")
try:
    from PIL import Image
except ImportError:
    print("GIF skipped: python3-pil is not installed")
else:
    images = [Image.fromarray(f) for f in frames]
    images[0].save(os.path.join(a.out, "episode.gif"), save_all=True, append_images=images[1:],
                   duration=250, loop=0)
    print(f"wrote {a.out}/episode.gif")
