"""Wall time for PPO (one process, one thread) to solve CartPole-v1: the first epoch with AverageEpRet >= 475.

Runs ``spinup_lite.ppo`` for at most ``--epochs`` epochs and reads its progress.txt: the ``Time`` column
is the training time in seconds since the start of the run (after imports and set-up).

Arguments tuned for this benchmark (the library defaults are Spinning Up's): ``steps_per_epoch=2000``
instead of 4000, i.e. twice as many, smaller updates for the same number of environment steps. Everything
else is PPO's default.

    python bench/bench_ppo_cartpole.py [--steps_per_epoch 2000] [--epochs 30] [--seed 0]
"""
import argparse
import contextlib
import csv
import io
import os
import tempfile
import time

import gymnasium as gym
import torch

from spinup_lite import ppo

SOLVED = 475.0


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps_per_epoch", type=int, default=2000)
    parser.add_argument("--epochs", type=int, default=30)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)

    out_dir = tempfile.mkdtemp(prefix="bench_ppo_cartpole_")
    start = time.time()
    with contextlib.redirect_stdout(io.StringIO()):  # the per-epoch tables would drown the result
        ppo(lambda: gym.make("CartPole-v1"), seed=args.seed, steps_per_epoch=args.steps_per_epoch,
            epochs=args.epochs, logger_kwargs=dict(output_dir=out_dir))
    total = time.time() - start
    with open(os.path.join(out_dir, "progress.txt")) as f:
        rows = list(csv.DictReader(f, delimiter="\t"))

    print("PPO on CartPole-v1, seed %d, steps_per_epoch=%d (run folder %s)"
          % (args.seed, args.steps_per_epoch, out_dir))
    for row in rows:
        print("  epoch %3d  AverageEpRet %6.1f  Time %6.1f s"
              % (int(row["Epoch"]), float(row["AverageEpRet"]), float(row["Time"])))
    solved = [row for row in rows if float(row["AverageEpRet"]) >= SOLVED]
    if solved:
        first = solved[0]
        print("solved (AverageEpRet >= %g) at epoch %d after %.1f s of training, %d env steps (target < 60 s)"
              % (SOLVED, int(first["Epoch"]), float(first["Time"]), int(float(first["TotalEnvInteracts"]))))
    else:
        print("not solved within %d epochs (%.1f s)" % (args.epochs, total))


if __name__ == "__main__":
    main()
