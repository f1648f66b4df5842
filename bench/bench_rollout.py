"""How much the on-policy rollout loop costs on top of the environment itself.

Measures, on HalfCheetah-v5 (MuJoCo), single process, one CPU thread:

* raw:     ``env.step`` with random actions from the action space (plus resets), nothing else;
* rollout: :func:`spinup_lite.algos.on_policy.collect_epoch` with the default actor-critic, i.e. the very
  loop VPG/TRPO/PPO run (policy forward pass, sampling, value estimate, buffer writes, bookkeeping),
  without any update.

With ``--num_envs 1 8`` both are measured for each number of environments: raw steps that many
environments in turn (``steps`` in all), the rollout steps them side by side with one batched policy
forward per step (``collect_epoch`` with ``num_envs``). It prints both rates in env steps per second and
their ratio (targets: at least 75 % with one environment, 90 % with 8), for each run and as the median over
the runs. Each run measures both loops right after each other, so a busy machine slows
both alike; the ratio is also given in CPU time of the process (``time.process_time``), which other programs
on a shared machine disturb less than wall-clock time.

    python bench/bench_rollout.py [--steps 20000] [--env HalfCheetah-v5] [--repeats 5] [--num_envs 1 8]
"""
import argparse
import os
import statistics
import time

import gymnasium as gym
import torch

from spinup_lite.algos import on_policy
from spinup_lite.algos.vpg import core
from spinup_lite.utils.logx import EpochLogger


def raw_steps_per_second(envs, n_steps):
    """``(wall-clock, CPU)`` steps per second of ``env.step`` with random actions, resets included.

    ``envs`` (a list) are stepped in turn, ``n_steps`` steps in all.
    """
    for i, env in enumerate(envs):
        env.reset(seed=i)
        env.action_space.seed(i)
    start, cpu_start = time.perf_counter(), time.process_time()
    for _ in range(n_steps // len(envs)):
        for env in envs:
            _, _, terminated, truncated, _ = env.step(env.action_space.sample())
            if terminated or truncated:
                env.reset()
    return n_steps / (time.perf_counter() - start), n_steps / (time.process_time() - cpu_start)


class _NoLogger(EpochLogger):
    """An EpochLogger that writes no files (only ``store`` is used by the rollout loop)."""

    def __init__(self):
        self.epoch_dict = {}


def rollout_steps_per_second(envs, n_steps):
    """``(wall-clock, CPU)`` steps per second of ``on_policy.collect_epoch`` with the default actor-critic."""
    torch.manual_seed(0)
    for i, env in enumerate(envs):
        env.reset(seed=i)
    ac = core.MLPActorCritic(envs[0].observation_space, envs[0].action_space)
    buf = on_policy.make_buffer(envs[0], n_steps, gamma=0.99, lam=0.97, num_envs=len(envs))
    logger = _NoLogger()
    start, cpu_start = time.perf_counter(), time.process_time()
    on_policy.collect_epoch(envs, ac, buf, logger, max_ep_len=1000)
    elapsed, cpu_elapsed = time.perf_counter() - start, time.process_time() - cpu_start
    buf.get()  # empties the buffer (and checks that it was filled exactly)
    return n_steps / elapsed, n_steps / cpu_elapsed


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="HalfCheetah-v5")
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=5, help="runs of the pair of measurements")
    parser.add_argument("--num_envs", type=int, nargs="+", default=[1], help="numbers of environments to measure")
    args = parser.parse_args()
    torch.set_num_threads(1)

    all_envs = [gym.make(args.env) for _ in range(max(args.num_envs))]
    print("environment: %s, %d steps per measurement, %d runs, load average at start %s"
          % (args.env, args.steps, args.repeats, " ".join("%.2f" % x for x in os.getloadavg())))
    for num_envs in args.num_envs:
        envs = all_envs[:num_envs]
        n_steps = args.steps // num_envs * num_envs
        print("num_envs=%d" % num_envs)
        ratios, cpu_ratios, raws, rollouts = [], [], [], []
        for run in range(args.repeats):
            raw, raw_cpu = raw_steps_per_second(envs, n_steps)
            rollout, rollout_cpu = rollout_steps_per_second(envs, n_steps)
            raws.append(raw)
            rollouts.append(rollout)
            ratios.append(rollout / raw)
            cpu_ratios.append(rollout_cpu / raw_cpu)
            print("  run %d: raw env.step %7.0f steps/s, rollout %7.0f steps/s: %5.1f %% (CPU time: %5.1f %%)"
                  % (run + 1, raw, rollout, 100 * ratios[-1], 100 * cpu_ratios[-1]))
        print("  median raw env.step:  %9.0f steps/s" % statistics.median(raws))
        print("  median rollout:       %9.0f steps/s" % statistics.median(rollouts))
        print("  rollout / raw:        %9.1f %%  median of the runs' ratios (target >= %d %%); CPU time: %.1f %%"
              % (100 * statistics.median(ratios), 75 if num_envs == 1 else 90, 100 * statistics.median(cpu_ratios)))
    print("load average at end:  %s" % " ".join("%.2f" % x for x in os.getloadavg()))


if __name__ == "__main__":
    main()
