"""Time for PPO to solve CartPole-v1, spinup_lite against Stable-Baselines3's default PPO, in one run.

"Solved" is the first training episode after which the mean return of the last 20 training episodes is at
least 475. Both libraries train on the same wrapped environment (:class:`EpisodeClock`), which stamps the
end of every training episode with the wall-clock and CPU time since the training call began (set-up
included) and the environment steps taken so far, and stops the run (by raising :class:`Solved`) once it is
solved. Every run is a fresh subprocess with one torch thread, so imports and warm-up cost both alike; the
runs alternate between the configurations, seed by seed.

Configurations (``--configs``):

* ``sb3``: ``stable_baselines3.PPO("MlpPolicy", env)``, all defaults (2048 steps per update, minibatches of
  64, 10 epochs, one environment);
* ``defaults``: ``spinup_lite.ppo`` at Spinning Up's defaults (4000 steps per epoch, full batch, one env);
* ``recommended``: the settings the PPO page recommends for CartPole (:data:`RECOMMENDED`);
* ``before``: ``defaults`` with the package found under ``--before OLD_ROOT`` (another copy of the
  repository), for "no slower than before".

It prints each run, then per configuration the medians over the seeds and their ratio to SB3's median
(wall-clock and CPU time), with the load average.

    python bench/bench_ppo_cartpole.py [--seeds 0 1 2] [--configs sb3 defaults recommended] [--before OLD_ROOT]
"""
import argparse
import collections
import json
import os
import statistics
import subprocess
import sys
import time

import gymnasium as gym

SOLVED = 475.0
WINDOW = 20
# What book/en/ppo.md recommends for CartPole-v1 (the page runs these settings and shows their curve).
RECOMMENDED = dict(num_envs=4, steps_per_epoch=2000, minibatch_size=128, update_epochs=10, target_kl=0.03)
REPO_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


class Solved(Exception):
    """Raised from inside the environment to stop a training run once it is solved."""


class EpisodeClock(gym.Wrapper):
    """Stamps the end of every episode: (wall s, CPU s, env steps so far, return), shared by all copies.

    ``record`` is a dict shared between the environments of one run: its ``start`` and ``cpu_start``
    (when training began), its ``steps`` (counted over every environment) and its ``episodes`` list.
    """

    def __init__(self, env, record):
        super().__init__(env)
        self.record = record
        self.episode_return = 0.0

    def reset(self, **kwargs):
        self.episode_return = 0.0
        return self.env.reset(**kwargs)

    def step(self, action):
        obs, rew, terminated, truncated, info = self.env.step(action)
        self.record["steps"] += 1
        self.episode_return += float(rew)
        if terminated or truncated:
            episodes = self.record["episodes"]
            episodes.append((time.perf_counter() - self.record["start"], time.process_time() - self.record["cpu_start"],
                             self.record["steps"], self.episode_return))
            last = [ret for *_, ret in episodes[-WINDOW:]]
            if len(last) == WINDOW and statistics.fmean(last) >= SOLVED:
                raise Solved()
        return obs, rew, terminated, truncated, info


def train(config, seed, max_steps):
    """One run in this process; returns its record (``solved`` is the episode tuple that solved it, or None).

    ``config``: ``'sb3'``, ``'defaults'``, ``'recommended'`` or a dict of ``spinup_lite.ppo`` arguments.
    """
    import torch

    torch.set_num_threads(1)
    record = dict(steps=0, episodes=[], start=time.perf_counter(), cpu_start=time.process_time())

    def make_env():
        return EpisodeClock(gym.make("CartPole-v1"), record)

    try:
        if config == "sb3":
            from stable_baselines3 import PPO

            PPO("MlpPolicy", make_env(), seed=seed, device="cpu", verbose=0).learn(total_timesteps=max_steps)
        else:
            import contextlib
            import io
            import tempfile

            from spinup_lite import ppo

            if isinstance(config, dict):  # a dict of ppo's arguments stands for itself (for trying settings)
                kwargs = dict(config)
            else:
                kwargs = dict(RECOMMENDED) if config == "recommended" else dict(steps_per_epoch=4000)
            kwargs["epochs"] = max_steps // kwargs["steps_per_epoch"]
            with contextlib.redirect_stdout(io.StringIO()), tempfile.TemporaryDirectory() as out:
                ppo(make_env, seed=seed, logger_kwargs=dict(output_dir=out), **kwargs)
        solved = None
    except Solved:
        solved = record["episodes"][-1]
    return dict(config=config, seed=seed, solved=solved, episodes=len(record["episodes"]), steps=record["steps"])


def run_in_subprocess(config, seed, max_steps, before):
    """Run :func:`train` in a fresh interpreter (``before``: import spinup_lite from that root instead)."""
    root = before if config == "before" else REPO_ROOT
    # spinup_lite is imported from PYTHONPATH (the old root for "before"); this file by its path.
    env = dict(os.environ, PYTHONPATH=root, OMP_NUM_THREADS="1")
    code = ("import importlib.util, json; spec = importlib.util.spec_from_file_location('b', %r); "
            "b = importlib.util.module_from_spec(spec); spec.loader.exec_module(b); "
            "print('RESULT', json.dumps(b.train(%r, %d, %d)))"
            % (os.path.abspath(__file__), "defaults" if config == "before" else config, seed, max_steps))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, cwd=root)
    for line in out.stdout.splitlines():
        if line.startswith("RESULT "):
            result = json.loads(line[len("RESULT "):])
            result["config"] = config
            return result
    raise RuntimeError("run %s seed %d failed:\n%s" % (config, seed, out.stderr[-3000:]))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--configs", nargs="+", default=["sb3", "defaults", "recommended"],
                        choices=["sb3", "defaults", "recommended", "before"])
    parser.add_argument("--before", help="root of another copy of the repository, for --configs before")
    parser.add_argument("--max_steps", type=int, default=200_000, help="give up after this many env steps")
    args = parser.parse_args()
    if "before" in args.configs and not args.before:
        parser.error("--configs before needs --before OLD_ROOT")

    print("PPO on CartPole-v1: time to a mean return >= %g over the last %d training episodes; load average "
          "at start %s" % (SOLVED, WINDOW, " ".join("%.2f" % x for x in os.getloadavg())))
    print("recommended = %s" % RECOMMENDED)
    results = collections.defaultdict(list)
    for seed in args.seeds:
        for config in args.configs:
            result = run_in_subprocess(config, seed, args.max_steps, args.before)
            results[config].append(result)
            if result["solved"]:
                wall, cpu, steps, _ = result["solved"]
                print("  %-11s seed %d: solved after %7.1f s (CPU %7.1f s), %6d env steps, %4d episodes"
                      % (config, seed, wall, cpu, steps, result["episodes"]), flush=True)
            else:
                print("  %-11s seed %d: not solved within %d steps" % (config, seed, result["steps"]), flush=True)

    def medians(config):
        solved = [r["solved"] for r in results[config] if r["solved"]]
        if len(solved) < len(results[config]):
            return None
        return [statistics.median(values) for values in zip(*solved)][:3]

    reference = medians("sb3") if "sb3" in results else None
    for config in args.configs:
        m = medians(config)
        if m is None:
            print("%-11s not solved by every seed" % config)
            continue
        line = "%-11s median %7.1f s (CPU %7.1f s), %6.0f env steps" % (config, m[0], m[1], m[2])
        if reference and config != "sb3":
            line += ": %.2fx SB3's time (CPU %.2fx; target <= 0.5x for recommended)" % (
                m[0] / reference[0], m[1] / reference[1])
        print(line)
    print("load average at end: %s" % " ".join("%.2f" % x for x in os.getloadavg()))


if __name__ == "__main__":
    main()
