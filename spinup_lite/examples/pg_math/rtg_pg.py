"""The reward-to-go policy gradient: ``simple_pg`` with one change, the weights.

    g = 1/|D| * sum over tau in D of sum_t grad log pi(a_t|s_t) * R_hat_t,   R_hat_t = sum_{t'>=t} r_{t'}

Run it:

    python -m spinup_lite.examples.pg_math.rtg_pg --env CartPole-v1

An action is now reinforced only by the rewards that came after it; everything else (policy, batches,
the update, the command line) is simple_pg's own code.
"""

from __future__ import annotations

import sys
from typing import Sequence

import numpy as np

from spinup_lite.examples.pg_math import simple_pg


def reward_to_go(rewards: Sequence[float]) -> np.ndarray:
    """``R_hat[t] = rewards[t] + rewards[t+1] + ... + rewards[T-1]``, the rewards from step t to the end."""
    rtgs = np.zeros(len(rewards))
    running = 0.0
    for t in reversed(range(len(rewards))):
        running += rewards[t]
        rtgs[t] = running
    return rtgs


def train(**kwargs):
    """:func:`simple_pg.train` with reward-to-go weights; same arguments and return value."""
    return simple_pg.train(weights=reward_to_go, **kwargs)


def main(argv=None) -> int:
    return simple_pg.main(argv, weights=reward_to_go, prog="rtg_pg",
                          description="Train a categorical policy with the reward-to-go policy gradient.")


if __name__ == "__main__":
    sys.exit(main())
