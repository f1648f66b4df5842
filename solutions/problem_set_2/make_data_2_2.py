"""Produce the data behind the solution of exercise 2.2 (committed under book/data/ex2_2/).

    python solutions/problem_set_2/make_data_2_2.py

Runs ``exercises/problem_set_2/exercise2_2.py``'s CPU-sized experiment: DDPG on Pendulum-v1 with the correct
and the bugged actor-critic, seeds 0, 10 and 20, hidden sizes (128, 128), 8 epochs of 2000 steps (the first
2000 random, updates from step 1000), six runs in all (3 min 13 s for all six, one torch thread, on a
two-core machine). Then it keeps only each run's
``progress.txt`` and ``config.json`` and writes the figure to ``book/data/ex2_2/ex2_2.png``.
"""
import os
import shutil
import sys

from make_data_2_1 import REPO, keep_only_small_files

DATA_DIR = os.path.join(REPO, "book", "data", "ex2_2")


def main():
    exercises_dir = os.path.join(REPO, "exercises", "problem_set_2")
    sys.path.insert(0, exercises_dir)
    # Each run is a subprocess that unpickles BuggedActorCritic by reference, so it must find the module too.
    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (exercises_dir, os.environ.get("PYTHONPATH")) if p)
    import exercise2_2

    import torch
    torch.set_num_threads(1)
    if os.path.isdir(DATA_DIR):
        shutil.rmtree(DATA_DIR)
    exercise2_2.run_experiment("small", data_dir=DATA_DIR)
    keep_only_small_files(DATA_DIR)
    exercise2_2.plot(DATA_DIR, save=os.path.join(DATA_DIR, "ex2_2.png"))


if __name__ == "__main__":
    main()
