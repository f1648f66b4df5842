"""Why the rollout steps a plain list of environments and not Gymnasium's SyncVectorEnv: CPU time of both.

Steps ``--num_envs`` HalfCheetah-v5 environments ``--steps`` times with the same random actions, once as a
plain Python loop over a list (what ``on_policy.collect_epoch`` does, resetting an environment whose
episode ended) and once through ``gymnasium.vector.SyncVectorEnv`` (same-step autoreset), alternating,
and prints the CPU time of each and their ratio.

    python bench/bench_vector_env.py [--num_envs 8] [--steps 1500] [--repeats 3]
"""
import argparse
import time

import gymnasium as gym
import numpy as np


def plain_loop(num_envs, actions):
    """(wall, CPU) seconds to step a list of environments through ``actions`` ``[T, num_envs, act_dim]``."""
    envs = [gym.make("HalfCheetah-v5") for _ in range(num_envs)]
    for i, env in enumerate(envs):
        env.reset(seed=i)
    start, cpu_start = time.perf_counter(), time.process_time()
    for step_actions in actions:
        for env, action in zip(envs, step_actions):
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
    return time.perf_counter() - start, time.process_time() - cpu_start


def sync_vector_env(num_envs, actions):
    """The same through ``SyncVectorEnv`` with same-step autoreset."""
    envs = gym.vector.SyncVectorEnv([lambda: gym.make("HalfCheetah-v5") for _ in range(num_envs)],
                                    autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
    envs.reset(seed=0)
    start, cpu_start = time.perf_counter(), time.process_time()
    for step_actions in actions:
        envs.step(step_actions)
    return time.perf_counter() - start, time.process_time() - cpu_start


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--num_envs", type=int, default=8)
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    for run in range(args.repeats):
        actions = rng.uniform(-1, 1, (args.steps, args.num_envs, 6)).astype(np.float32)
        (loop_wall, loop_cpu), (sync_wall, sync_cpu) = plain_loop(args.num_envs, actions), \
            sync_vector_env(args.num_envs, actions)
        print("run %d: plain loop %.3f s (CPU %.3f s), SyncVectorEnv %.3f s (CPU %.3f s): SyncVectorEnv / loop "
              "CPU time %.3f" % (run + 1, loop_wall, loop_cpu, sync_wall, sync_cpu, sync_cpu / loop_cpu))


if __name__ == "__main__":
    main()
