"""One gradient update of DDPG, TD3 or SAC in isolation, two variants interleaved in one process.

    python bench/bench_update.py sac --compare adam      # torch.optim.Adam(fused=True) vs off_policy.FusedAdam
    python bench/bench_update.py td3 --compare threads   # one vs two torch threads

Both variants are the real ``update`` of the training function (Hopper-v5, default (400, 300) networks, batch
100), each on its own replay buffer of 5000 random Hopper-shaped transitions, with denormals flushed as in
``train_loop``. The script alternates short blocks of updates of the two variants and reports the median
time per update of each and the median of the block-by-block ratios, so that a slow phase of a shared machine
hits both alike. ``--compare adam`` measures CPU time of this thread (the variants differ only in Python and
kernel work); ``--compare threads`` measures wall-clock time (CPU time adds the threads up).
"""
import argparse
import contextlib
import io
import os
import statistics
import tempfile
import time

import gymnasium as gym
import numpy as np
import torch

import spinup_lite
from spinup_lite.algos import off_policy


def build_update(algo, adam_class):
    """The ``update`` closure of a real training call (its loop is skipped), with a buffer of random data."""
    captured = {}

    def capture(env, test_env, logger, replay_buffer, get_action, update, *args, **kwargs):
        captured.update(update=update, buffer=replay_buffer, logger=logger)

    real_loop, real_adam = off_policy.train_loop, off_policy.FusedAdam
    off_policy.train_loop, off_policy.FusedAdam = capture, adam_class
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            getattr(spinup_lite, algo)(lambda: gym.make("Hopper-v5"), seed=0, replay_size=10000,
                                       logger_kwargs=dict(output_dir=tempfile.mkdtemp(prefix="bench_update_")))
    finally:
        off_policy.train_loop, off_policy.FusedAdam = real_loop, real_adam
    rng = np.random.default_rng(0)
    for _ in range(5000):
        captured["buffer"].store(rng.standard_normal(11), rng.uniform(-1, 1, 3), rng.standard_normal(),
                                 rng.standard_normal(11), False)
    return captured


def torch_adam(params, lr):
    """What the algorithms used before FusedAdam."""
    return torch.optim.Adam(params, lr=lr, fused=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("algo", choices=["ddpg", "td3", "sac"])
    parser.add_argument("--compare", choices=["adam", "threads"], default="adam")
    parser.add_argument("--blocks", type=int, default=25, help="blocks of 10 updates per variant")
    args = parser.parse_args()

    if args.compare == "adam":
        torch.set_num_threads(1)
        variants = {"torch Adam(fused=True)": (build_update(args.algo, torch_adam), 1),
                    "off_policy.FusedAdam": (build_update(args.algo, off_policy.FusedAdam), 1)}
        clock = time.thread_time
    else:
        run = build_update(args.algo, off_policy.FusedAdam)
        variants = {"1 thread": (run, 1), "2 threads": (run, 2)}
        clock = time.perf_counter
    counter = iter(range(10 ** 9))
    times = {name: [] for name in variants}
    with off_policy.denormals_flushed_to_zero():
        for _ in range(args.blocks):
            for name, (run, threads) in variants.items():
                torch.set_num_threads(threads)
                for _ in range(3):      # warm-up after switching
                    run["update"](run["buffer"].sample_batch(100), next(counter))
                start = clock()
                for _ in range(10):
                    run["update"](run["buffer"].sample_batch(100), next(counter))
                times[name].append((clock() - start) / 10 * 1e3)
                run["logger"].epoch_dict.clear()
    (name_a, a), (name_b, b) = times.items()
    unit = "CPU ms" if args.compare == "adam" else "ms (wall-clock)"
    print("%s update, %s per update (medians of %d blocks): %s %.2f, %s %.2f; ratio %s / %s: %.3f "
          "(median of paired blocks); load average %s"
          % (args.algo.upper(), unit, args.blocks, name_a, statistics.median(a), name_b, statistics.median(b),
             name_b, name_a, statistics.median(y / x for x, y in zip(a, b)),
             " ".join("%.2f" % x for x in os.getloadavg())))


if __name__ == "__main__":
    main()
