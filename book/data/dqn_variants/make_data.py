"""Produce the runs behind three sections of the DQN page (committed in this folder).

    python book/data/dqn_variants/make_data.py

Trains ``spinup_lite.dqn`` on CartPole-v1, one torch thread, one run after the other:

* ``dqn_zoo_s0`` and ``double_zoo_s0``: the RL Zoo's tuned CartPole-v1 settings (``ZOO`` below, mapped to our
  arguments) at the Zoo's budget of 50000 steps, seed 0, plain DQN and ``double=True``; their networks are
  kept, for the overestimation section;
* ``dueling_s0``: the arguments of the page's own run (``PAGE_RUN``; the page checks that they are still its
  own) with ``dueling=True``, seed 0, network kept;
* ``n1_s{0,1}`` and ``n3_s{0,1}``: ``PAGE_RUN`` with ``n_step`` = 1 and 3, seeds 0 and 1.

Each folder keeps ``config.json``, ``progress.txt`` and ``env.json``, and the runs named above keep their
model (``pyt_save/``). The checkpoints (which hold the replay buffer) and the logs are deleted. The time each
run took is in its progress.txt (Time) and in ``README.md`` beside the runs. ``python make_data.py NAME ...``
remakes only the runs named.
"""
import os
import shutil
import sys
from pathlib import Path

import gymnasium as gym
import torch

from spinup_lite import dqn

HERE = Path(__file__).resolve().parent
PAGE_RUN = dict(ac_kwargs=dict(hidden_sizes=(64, 64)), steps_per_epoch=5000, epochs=6, lr=1e-3, batch_size=64,
                learning_starts=1000, train_every=2, gradient_steps=1, target_update_every=500, eps_end=0.05,
                eps_decay_steps=10000, num_test_episodes=5, max_ep_len=500, seed=0)
# rl-baselines3-zoo, hyperparams/dqn.yml, CartPole-v1: n_timesteps 5e4, learning_rate 2.3e-3, batch_size 64,
# buffer_size 1e5, learning_starts 1000, gamma 0.99, target_update_interval 10, train_freq 256,
# gradient_steps 128, exploration_fraction 0.16 (of 5e4 steps: 8000), exploration_final_eps 0.04,
# net_arch [256, 256].
ZOO = dict(ac_kwargs=dict(hidden_sizes=(256, 256)), steps_per_epoch=5000, epochs=10, lr=2.3e-3, batch_size=64,
           replay_size=100000, learning_starts=1000, gamma=0.99, target_update_every=10, train_every=256,
           gradient_steps=128, eps_end=0.04, eps_decay_steps=8000, num_test_episodes=5, max_ep_len=500, seed=0)
RUNS = {"dqn_zoo_s0": dict(ZOO), "double_zoo_s0": dict(ZOO, double=True),
        "dueling_s0": dict(PAGE_RUN, dueling=True, seed=0),
        **{f"n{n}_s{seed}": dict(PAGE_RUN, n_step=n, seed=seed) for seed in (0, 1) for n in (1, 3)}}
WITH_MODEL = ("dqn_zoo_s0", "double_zoo_s0", "dueling_s0")
KEEP = {"config.json", "progress.txt", "env.json"}
KEEP_MODEL = {"pyt_save/model.pt", "pyt_save/model_info.json"}


def prune(run_dir, keep):
    """Delete every file of ``run_dir`` whose path (relative, with /) is not in ``keep``, then empty folders."""
    for path in sorted(run_dir.rglob("*"), reverse=True):
        relative = path.relative_to(run_dir).as_posix()
        if path.is_file() and relative not in keep:
            path.unlink()
        elif path.is_dir() and not any(path.iterdir()):
            path.rmdir()


def main(names):
    """Make the runs ``names`` (all of ``RUNS`` when empty), then write README.md for every run present."""
    torch.set_num_threads(1)
    for name in names or RUNS:
        run_dir = HERE / name
        shutil.rmtree(run_dir, ignore_errors=True)
        dqn(lambda: gym.make("CartPole-v1"), logger_kwargs=dict(output_dir=str(run_dir), exp_name=name),
            **RUNS[name])
        prune(run_dir, KEEP | (KEEP_MODEL if name in WITH_MODEL else set()))
    lines = ["# DQN variants on CartPole-v1 (the DQN page's overestimation, dueling and n-step sections)", "",
             "Made by `python book/data/dqn_variants/make_data.py [RUN ...]` (see its docstring), one torch thread, "
             f"on a shared machine ({os.cpu_count()} CPUs visible). Training time of each run (its last Time):", ""]
    for name in RUNS:
        progress = HERE / name / "progress.txt"
        if progress.is_file():
            rows = progress.read_text().splitlines()
            seconds = float(rows[-1].split("\t")[rows[0].split("\t").index("Time")])
            lines.append(f"- `{name}`: {seconds:.0f} s")
    (HERE / "README.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
