"""Throughput of spinup_lite's DQN against stable-baselines3's, with the RL Zoo's settings for the task.

    python bench/bench_dqn.py                          # CartPole-v1, 2 x 5000 steps, ours and SB3's alternating
    python bench/bench_dqn.py --env Acrobot-v1 --repeats 3 --steps 10000

What is measured: environment steps per second *including the gradient updates*, with the settings of the
returns benchmark's ``zoo`` budget for the task (``bench/returns_suite.py``: ``ZOO_DQN``, the same table both
libraries' benchmark runs use; CartPole-v1: (256, 256) network, batch 64, 128 gradient steps every 256
environment steps, a target copy every 10 steps). Each run takes ``2 * steps`` steps and the second half is
timed, so that the window has updates throughout (``learning_starts`` is at most 1000) and no set-up cost.
spinup_lite is timed from its own progress rows (the Time column of epoch 2 minus epoch 1, with test episodes
switched off; the end-of-epoch logging and checkpoint are inside the window); SB3 with a callback at the same
two steps. Both also report the CPU time of the process over the same window, which a busy machine disturbs
less than wall-clock time (with one torch thread).

Each configuration runs in a fresh subprocess, the two libraries alternating ``--repeats`` times; the ratio
printed is the median of the paired ratios (each spinup_lite run against the SB3 run right after it), with the
ratio of the median CPU times per step beside it. Requires stable-baselines3 (``bench/requirements.txt``).
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import returns_suite   # bench/ is sys.path[0] when this file runs as a script
from bench_off_policy import sb3_step_timer


def zoo_settings(env_id):
    """The zoo budget's arguments for ``env_id`` (spinup_lite's names), without the run's length."""
    settings = returns_suite.BUDGETS["zoo"].settings(returns_suite.DISCRETE, env_id)
    hidden = settings.pop("hidden_sizes")
    for key in ("activation", "steps_per_epoch", "epochs", "num_test_episodes"):
        settings.pop(key)
    return hidden, settings


def run_spinup_lite(env_id, steps):
    import gymnasium as gym
    import torch

    import spinup_lite
    from spinup_lite.utils.logx import EpochLogger

    hidden, settings = zoo_settings(env_id)
    cpu_marks = []
    real_dump = EpochLogger.dump_tabular

    def timed_dump(self):   # CPU seconds of this process at the end of each epoch, next to the Time column
        real_dump(self)
        cpu_marks.append(time.process_time())

    EpochLogger.dump_tabular = timed_dump
    out_dir = tempfile.mkdtemp(prefix="bench_dqn_")
    spinup_lite.dqn(lambda: gym.make(env_id), ac_kwargs=dict(hidden_sizes=hidden, activation=torch.nn.ReLU),
                    seed=0, steps_per_epoch=steps, epochs=2, num_test_episodes=0,
                    logger_kwargs=dict(output_dir=out_dir), **settings)
    with open(os.path.join(out_dir, "progress.txt")) as f:
        header, *rows = [line.rstrip("\n").split("\t") for line in f]
    times = [float(row[header.index("Time")]) for row in rows]
    return dict(steps_per_s=steps / (times[1] - times[0]), cpu_ms_per_step=(cpu_marks[1] - cpu_marks[0]) / steps * 1e3)


def run_sb3(env_id, steps):
    import gymnasium as gym
    from stable_baselines3 import DQN

    hidden, s = zoo_settings(env_id)
    model = DQN("MlpPolicy", gym.make(env_id), learning_rate=s["lr"], buffer_size=s["replay_size"],
                learning_starts=s["learning_starts"], batch_size=s["batch_size"], gamma=s["gamma"],
                train_freq=s["train_every"], gradient_steps=s["gradient_steps"],
                target_update_interval=s["target_update_every"], exploration_fraction=s["eps_decay_steps"] / (2 * steps),
                exploration_final_eps=s["eps_end"], policy_kwargs=dict(net_arch=list(hidden)), device="cpu", seed=0,
                verbose=0)
    timer = sb3_step_timer({steps, 2 * steps})
    model.learn(total_timesteps=2 * steps, callback=timer)
    (wall_1, cpu_1), (wall_2, cpu_2) = timer.times[steps], timer.times[2 * steps]
    return dict(steps_per_s=steps / (wall_2 - wall_1), cpu_ms_per_step=(cpu_2 - cpu_1) / steps * 1e3)


def run_child(args, lib):
    cmd = [sys.executable, os.path.abspath(__file__), "--child", lib, "--env", args.env, "--steps", str(args.steps)]
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = dict(os.environ, PYTHONPATH=root + os.pathsep + os.environ.get("PYTHONPATH", ""), OMP_NUM_THREADS="1")
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
    if proc.returncode != 0 or not lines:
        sys.exit("%s failed:\n%s" % (lib, proc.stderr[-3000:]))
    return json.loads(lines[-1][len("RESULT "):])


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default="CartPole-v1", choices=sorted(returns_suite.ZOO_DQN))
    parser.add_argument("--steps", type=int, default=5000, help="timed environment steps (run length 2x)")
    parser.add_argument("--repeats", type=int, default=3, help="alternate the two libraries this many times")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        import torch
        torch.set_num_threads(1)
        result = (run_spinup_lite if args.child == "spinup_lite" else run_sb3)(args.env, args.steps)
        print("RESULT " + json.dumps(result))
        return
    hidden, settings = zoo_settings(args.env)
    print("%s, the RL Zoo's DQN settings (%s, network %s), %d timed steps after %d, one torch thread"
          % (args.env, ", ".join("%s=%s" % item for item in settings.items()), hidden, args.steps, args.steps))
    print("load average at start: %s" % " ".join("%.2f" % x for x in os.getloadavg()))
    results = {"spinup_lite": [], "sb3": []}
    for _ in range(args.repeats):
        for lib in results:
            results[lib].append(run_child(args, lib))
            print("  %-12s %7.1f steps/s, %.3f CPU ms/step" % (lib, results[lib][-1]["steps_per_s"],
                                                              results[lib][-1]["cpu_ms_per_step"]), flush=True)
    for lib, runs in results.items():
        print("%-12s median %7.1f steps/s, %.3f CPU ms/step" % (
            lib, statistics.median(r["steps_per_s"] for r in runs), statistics.median(r["cpu_ms_per_step"] for r in runs)))
    paired = [ours["steps_per_s"] / theirs["steps_per_s"] for ours, theirs in zip(results["spinup_lite"], results["sb3"])]
    cpu = (statistics.median(r["cpu_ms_per_step"] for r in results["sb3"])
           / statistics.median(r["cpu_ms_per_step"] for r in results["spinup_lite"]))
    print("ratio spinup_lite / SB3: %.2fx in steps/s (median of paired runs: %s), %.2fx in CPU time per step "
          "(medians); goal >= 1.5x" % (statistics.median(paired), ", ".join("%.2f" % x for x in paired), cpu))
    print("load average at end: %s" % " ".join("%.2f" % x for x in os.getloadavg()))
    print("JSON " + json.dumps(dict(results, ratio=statistics.median(paired), cpu_ratio=cpu)))


if __name__ == "__main__":
    main()
