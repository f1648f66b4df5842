"""How much the on-policy rollout loop costs on top of the environment itself.

Measures, on HalfCheetah-v5 (MuJoCo), single process, one CPU thread:

* raw:     ``env.step`` with random actions from the action space (plus resets), nothing else;
* rollout: :func:`spinup_lite.algos.on_policy.collect_epoch` with the default actor-critic, i.e. the very
  loop VPG/TRPO/PPO run (policy forward pass, sampling, value estimate, buffer writes, bookkeeping),
  without any update.

It prints both rates in env steps per second and their ratio (the target is at least 60%).

    python bench/bench_rollout.py [--steps 20000] [--env HalfCheetah-v5] [--repeats 3]
"""
import argparse
import time

import gymnasium as gym
import torch

from spinup_lite.algos import on_policy
from spinup_lite.algos.vpg import core
from spinup_lite.utils.logx import EpochLogger


def raw_steps_per_second(env, n_steps):
    env.reset(seed=0)
    env.action_space.seed(0)
    start = time.perf_counter()
    for _ in range(n_steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    return n_steps / (time.perf_counter() - start)


class _NoLogger(EpochLogger):
    """An EpochLogger that writes no files (only ``store`` is used by the rollout loop)."""

    def __init__(self):
        self.epoch_dict = {}


def rollout_steps_per_second(env, n_steps):
    torch.manual_seed(0)
    env.reset(seed=0)
    ac = core.MLPActorCritic(env.observation_space, env.action_space)
    buf = on_policy.make_buffer(env, n_steps, gamma=0.99, lam=0.97)
    logger = _NoLogger()
    start = time.perf_counter()
    on_policy.collect_epoch(env, ac, buf, logger, max_ep_len=1000)
    elapsed = time.perf_counter() - start
    buf.get()  # empties the buffer (and checks that it was filled exactly)
    return n_steps / elapsed


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="HalfCheetah-v5")
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=3, help="take the best of this many runs of each")
    args = parser.parse_args()
    torch.set_num_threads(1)

    env = gym.make(args.env)
    # Alternate the two measurements so that a busy machine slows both alike; keep the best of each.
    raw, rollout = 0.0, 0.0
    for _ in range(args.repeats):
        raw = max(raw, raw_steps_per_second(env, args.steps))
        rollout = max(rollout, rollout_steps_per_second(env, args.steps))
    print("environment:          %s, %d steps per measurement, best of %d" % (args.env, args.steps, args.repeats))
    print("raw env.step:         %9.0f steps/s" % raw)
    print("on-policy rollout:    %9.0f steps/s" % rollout)
    print("rollout / raw:        %9.1f %%  (target >= 60 %%)" % (100.0 * rollout / raw))


if __name__ == "__main__":
    main()
