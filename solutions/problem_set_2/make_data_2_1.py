"""Produce the data behind the solution of exercise 2.1 (committed under book/data/ex2_1/).

    python solutions/problem_set_2/make_data_2_1.py

Runs ``exercises/problem_set_2/exercise2_1.py``'s CPU-sized experiment: TRPO on Hopper-v5,
``train_v_iters`` 0 and 80, seeds 0, 10 and 20, 60 epochs of 4000 steps each (240,000 steps per run, six
runs, 50 to 100 seconds each on one CPU core). Then it keeps only each run's ``progress.txt`` and ``config.json`` (the
saved models are not needed for the plot) and writes the figure to ``book/data/ex2_1/ex2_1.png``.
"""
import os
import shutil
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
DATA_DIR = os.path.join(REPO, "book", "data", "ex2_1")
KEEP = ("progress.txt", "config.json")


def keep_only_small_files(root):
    """Delete everything under ``root`` except the files the plot needs."""
    for folder, dirs, files in os.walk(root, topdown=False):
        for name in files:
            if name not in KEEP and not name.endswith(".png"):
                os.remove(os.path.join(folder, name))
        for name in dirs:
            path = os.path.join(folder, name)
            if not os.listdir(path):
                os.rmdir(path)


def main():
    sys.path.insert(0, os.path.join(REPO, "exercises", "problem_set_2"))
    import exercise2_1

    import torch
    torch.set_num_threads(1)
    if os.path.isdir(DATA_DIR):
        shutil.rmtree(DATA_DIR)
    env_name, epochs, steps = exercise2_1.SETTINGS["small"]
    exercise2_1.run_experiment(env_name, epochs, steps, data_dir=DATA_DIR)
    keep_only_small_files(DATA_DIR)
    exercise2_1.plot(DATA_DIR, save=os.path.join(DATA_DIR, "ex2_1.png"))


if __name__ == "__main__":
    main()
