"""The zero of the benchmark's normalised scores: a uniformly random policy's average return on each task.

    python bench/random_returns.py              # writes book/data/bench/random_returns.json (about a minute)
    python bench/random_returns.py --check      # recomputes and compares with the committed file

The benchmarks page reads the committed file instead of simulating the random policy every time the book is
built: the numbers are then data that git keeps, like the runs they normalise, and the build is faster. Each
number is :func:`spinup_lite.utils.benchmark.random_policy_return` on one task of ``returns_suite.ENVS``
(10 episodes, seed 0: the action space and the episode resets are seeded, so the same library versions give
the same numbers). The file also records the command, the episodes, the seed and the versions of Gymnasium
and MuJoCo that produced it.
"""
from __future__ import annotations

import argparse
import json
import os.path as osp
import sys

HERE = osp.dirname(osp.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, osp.dirname(HERE))

import returns_suite as suite  # noqa: E402

from spinup_lite.utils import benchmark  # noqa: E402

OUTPUT = osp.join(osp.dirname(HERE), "book", "data", "bench", "random_returns.json")
COMMAND = "python bench/random_returns.py"
EPISODES, SEED = 10, 0


def compute(envs=suite.ENVS, episodes=EPISODES, seed=SEED):
    """The file's content: ``returns`` maps each task's folder spelling (``'hopper-v5'``) to its random return."""
    import gymnasium
    import mujoco

    return dict(command=COMMAND, episodes=episodes, seed=seed,
                versions=dict(gymnasium=gymnasium.__version__, mujoco=mujoco.__version__),
                returns={env.lower(): benchmark.random_policy_return(env, episodes=episodes, seed=seed)
                         for env in envs})


def main(argv=None):
    parser = argparse.ArgumentParser(prog=COMMAND, description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare with the committed file, write nothing")
    args = parser.parse_args(argv)
    data = compute()
    if args.check:
        with open(OUTPUT) as f:
            committed = json.load(f)
        differ = [env for env, value in data["returns"].items()
                  if abs(committed["returns"].get(env, float("nan")) - value) > 1e-6 * max(1.0, abs(value))]
        print("differs: " + ", ".join(differ) if differ else "the committed random returns are reproduced")
        return 1 if differ else 0
    with open(OUTPUT, "w") as f:
        json.dump(data, f, indent=2)
        f.write("\n")
    print("wrote " + osp.relpath(OUTPUT, osp.dirname(HERE)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
