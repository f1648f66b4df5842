"""Produce the runs behind the dueling and n-step sections of the DQN page (committed in this folder).

    python book/data/dqn_variants/make_data.py

Trains ``spinup_lite.dqn`` on CartPole-v1 with the arguments of the page's own run (``PAGE_RUN`` below; the
page checks that they are still its own), one torch thread, one run after the other:

* ``n1_s{0,1,2}`` and ``n3_s{0,1,2}``: ``n_step`` = 1 and 3, seeds 0, 1 and 2;
* ``dueling_s0``: ``dueling=True``, seed 0, with its trained network kept (``pyt_save/``).

Each folder keeps ``config.json``, ``progress.txt`` and ``env.json``; ``dueling_s0`` also keeps the model. The
checkpoints (which hold the replay buffer) and the logs are deleted. The time the whole script took is written
to ``README.md`` beside the runs.
"""
import os
import shutil
import time
from pathlib import Path

import gymnasium as gym
import torch

from spinup_lite import dqn

HERE = Path(__file__).resolve().parent
PAGE_RUN = dict(ac_kwargs=dict(hidden_sizes=(64, 64)), steps_per_epoch=5000, epochs=6, lr=1e-3, batch_size=64,
                learning_starts=1000, train_every=2, gradient_steps=1, target_update_every=500, eps_end=0.05,
                eps_decay_steps=10000, num_test_episodes=5, max_ep_len=500, seed=0)
RUNS = {**{f"n{n}_s{seed}": dict(n_step=n, seed=seed) for n in (1, 3) for seed in (0, 1, 2)},
        "dueling_s0": dict(dueling=True, seed=0)}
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


def main():
    torch.set_num_threads(1)
    start = time.time()
    for name, changes in RUNS.items():
        run_dir = HERE / name
        shutil.rmtree(run_dir, ignore_errors=True)
        dqn(lambda: gym.make("CartPole-v1"), logger_kwargs=dict(output_dir=str(run_dir), exp_name=name),
            **dict(PAGE_RUN, **changes))
        prune(run_dir, KEEP | (KEEP_MODEL if changes.get("dueling") else set()))
    minutes = (time.time() - start) / 60
    (HERE / "README.md").write_text(
        "# DQN variants on CartPole-v1 (the DQN page's dueling and n-step sections)\n\n"
        f"Made by `python book/data/dqn_variants/make_data.py` (see its docstring) in {minutes:.0f} minutes, "
        f"one torch thread, on a shared two-core machine ({os.cpu_count()} CPUs visible).\n")


if __name__ == "__main__":
    main()
