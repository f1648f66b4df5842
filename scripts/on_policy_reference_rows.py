"""Progress rows of short seeded PPO runs at the defaults (one environment, full batch), for a regression test.

tests/algos/test_on_policy.py runs :func:`ppo_run` with the working tree's code and compares every column but
``Time`` with the rows this script wrote, as text: the default path must give Spinning Up's numbers to the
last digit. The committed rows were made with the code before ``num_envs`` and the minibatch options existed
(commit b1dde0c), as

    mkdir /tmp/old && git archive b1dde0c | tar -x -C /tmp/old
    PYTHONPATH=/tmp/old python scripts/on_policy_reference_rows.py tests/algos/reference_rows

(``spinup_lite`` is imported from PYTHONPATH, this file is run by its path.) Floating-point results can
differ on another CPU or torch build; regenerate the rows there with the old code before blaming the new.
"""
import contextlib
import csv
import io
import os
import sys

# The runs: CartPole-v1 (categorical policy) and Pendulum-v1 (Gaussian policy, clipped actions).
RUNS = dict(cartpole="CartPole-v1", pendulum="Pendulum-v1")
KWARGS = dict(seed=3, steps_per_epoch=600, epochs=3, max_ep_len=200, train_pi_iters=5, train_v_iters=5)


def ppo_run(env_id, out_dir):
    """Train PPO with :data:`KWARGS` on ``env_id`` into ``out_dir``; return its rows without ``Time``."""
    import gymnasium as gym
    import torch

    from spinup_lite import ppo

    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            ppo(lambda: gym.make(env_id), logger_kwargs=dict(output_dir=out_dir), **KWARGS)
    finally:
        torch.set_num_threads(previous)
    return rows_without_time(os.path.join(out_dir, "progress.txt"))


def rows_without_time(path):
    """The rows of a progress file as lists of cells (text, as written), the Time column left out."""
    with open(path) as f:
        rows = list(csv.reader(f, delimiter="\t"))
    keep = [i for i, name in enumerate(rows[0]) if name != "Time"]
    return [[row[i] for i in keep] for row in rows]


def main():
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    for name, env_id in RUNS.items():
        rows = ppo_run(env_id, os.path.join(out, "run_" + name))
        with open(os.path.join(out, "ppo_%s.tsv" % name), "w", newline="") as f:
            csv.writer(f, delimiter="\t", lineterminator="\n").writerows(rows)
        print("wrote", os.path.join(out, "ppo_%s.tsv" % name))


if __name__ == "__main__":
    main()
