"""How fast an off-policy update could possibly be on this machine: its matrix products alone, against SB3.

    python bench/bench_update_ceiling.py                     # SAC, TD3 and DDPG, 12 blocks each
    python bench/bench_update_ceiling.py --algos sac --blocks 20

Every update of SAC, TD3 and DDPG multiplies the same matrices whatever runs it: eager PyTorch, a compiled
graph or a hand-written backward pass. The rest of its time (autograd's bookkeeping, PyTorch's per-operation
cost, the small element-wise kernels, Adam) is what any speed-up can remove. So the time of the matrix
products alone is a floor under the update's time, and SB3's update time divided by that floor is a ceiling
on the CPU-time ratio against SB3 that any implementation of the same update can reach on this machine.

What is run, per algorithm, on Hopper-v5 with (400, 300) networks and batch 100, one torch thread, ours and
the replayed products with denormals flushed to zero (as ``train_loop`` does), SB3 without (as it comes, the
configuration issue 30's targets name) unless said otherwise:

- **ours**: the real ``update`` of the training function (``bench_update.build_update``), on a buffer of 5000
  random transitions;
- **ours, products only**: the matrix products that two consecutive updates make (``aten::mm`` and
  ``aten::addmm``, recorded by a ``TorchDispatchMode`` from the real update, forward and backward passes both),
  replayed on fresh operands of the same shapes and memory layouts, without autograd;
- **ours, products, Adam and polyak**: the same, with the optimizer steps' fused Adam kernels
  (``aten::_fused_adam_``) and the target networks' polyak averaging (``aten::_foreach_lerp_``), replayed
  likewise: work that any implementation of the algorithm must do too, and that is bound by memory (each
  reads and writes every parameter, Adam also both moment estimates), so no compiler makes it cheaper;
- **SB3**: ``model.train(gradient_steps=1)`` of stable-baselines3's model with the settings of
  ``bench_off_policy.py`` (``make_sb3_model``), on 5000 random transitions;
- **SB3, products only**: the same recording for SB3's update;
- **SB3's training loop**: a second SB3 model trains with ``learn`` as in ``bench_off_policy.py`` (1000 random
  steps, then 50 updates every 50 steps): ``--steps`` untimed steps first, then ``--steps`` more, one chunk per
  block, each timed (SB3 slows down as it trains, so its early steps would understate it);
- **raw env.step**: 500 steps of Hopper-v5 with random actions, per block.

Per block, SB3's CPU time per training step over (our products alone + one raw ``env.step``) is the ceiling on
the per-step CPU-time ratio that issue 30 targets: the least any implementation of our algorithm spends on a
step is one update's products and the environment's step. Its median over the blocks is printed.

All seven alternate in short blocks and CPU time of this thread is measured, so that a slow phase of a shared
machine hits all of them alike; the medians of the blocks are printed, with the ceiling. Two consecutive
updates are recorded and timed because TD3 updates its policy every second update.

Requires stable-baselines3 (``bench/requirements.txt``).
"""
import argparse
import collections
import itertools
import os
import statistics
import time

import gymnasium as gym
import numpy as np
import torch
from torch.utils._python_dispatch import TorchDispatchMode

from bench_off_policy import ENV_ID, make_sb3_model
from bench_update import build_update
from spinup_lite.algos import off_policy

MATRIX_PRODUCTS = (torch.ops.aten.mm.default, torch.ops.aten.addmm.default)
ADAM_STEP = torch.ops.aten._fused_adam_.default     # FusedAdam's one kernel per step (optimizer state and all)
POLYAK = torch.ops.aten._foreach_lerp_.Scalar        # off_policy.polyak_update: the target networks' averaging
UPDATES_PER_CALL = 2      # TD3's policy changes every second update: time updates in pairs
WARMUP = 1000             # random steps before SB3's timed learn loop, as in bench_off_policy.py


class Operand(collections.namedtuple("Operand", "shape stride dtype")):
    """What a recorded operator was given in place of a tensor: its shape, memory layout and type."""


def _layout(value):
    if isinstance(value, torch.Tensor):
        return Operand(value.shape, value.stride(), value.dtype)
    if isinstance(value, (list, tuple)):
        return [_layout(item) for item in value]
    if isinstance(value, dict):
        return {key: _layout(item) for key, item in value.items()}
    return value


class RecordOperators(TorchDispatchMode):
    """Records every call of the given operators while active: the operator and its operands' layouts."""

    def __init__(self, operators=MATRIX_PRODUCTS):
        super().__init__()
        self.operators = operators
        self.calls = []

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        kwargs = kwargs or {}
        if func in self.operators:
            self.calls.append((func, _layout(list(args)), _layout(kwargs)))
        return func(*args, **kwargs)


def replay(calls, seed=0):
    """A function that calls the recorded operators again, on fresh operands of the same layouts.

    The operands hold numbers between 0.5 and 1.5: no denormal that would slow a kernel down, no negative
    second moment for Adam.

    Returns:
        ``(run, gflop)``: ``run()`` makes every call once; ``gflop`` is the floating-point work of the matrix
        products among them.
    """
    generator = torch.Generator().manual_seed(seed)

    def fresh(item):
        if isinstance(item, Operand):
            tensor = torch.empty_strided(item.shape, item.stride, dtype=item.dtype)
            return tensor.copy_(torch.rand(item.shape, generator=generator) + 0.5)
        if isinstance(item, list):
            return [fresh(x) for x in item]
        if isinstance(item, dict):
            return {key: fresh(value) for key, value in item.items()}
        return item

    prepared, flop = [], 0
    for func, layout, kwargs in calls:
        args = fresh(layout)
        if func in MATRIX_PRODUCTS:
            first, second = args[-2], args[-1]        # mm(a, b) and addmm(bias, a, b): the last two multiply
            flop += 2 * first.shape[0] * first.shape[1] * second.shape[1]
        prepared.append((func, args, fresh(kwargs)))

    def run():
        for func, args, kwargs in prepared:
            func(*args, **kwargs)

    return run, flop / 1e9


def ours(algo):
    """Our ``update``, as a function of no arguments that runs UPDATES_PER_CALL consecutive updates."""
    captured = build_update(algo, off_policy.FusedAdam)
    counter = itertools.count()

    def step():
        for _ in range(UPDATES_PER_CALL):
            captured["update"](captured["buffer"].sample_batch(100), next(counter))
        captured["logger"].epoch_dict.clear()

    return step


def as_it_comes(fn):
    """``fn`` with denormal floats computed as such, SB3's setting (flushing them is our train_loop's)."""
    def call(*args, **kwargs):
        torch.set_flush_denormal(False)
        try:
            return fn(*args, **kwargs)
        finally:
            torch.set_flush_denormal(True)

    return call


def sb3(algo):
    """SB3's update, as a function of no arguments that runs UPDATES_PER_CALL consecutive gradient steps."""
    from stable_baselines3.common.logger import configure

    model = make_sb3_model(algo, warmup=0, update_every=1)
    model.set_logger(configure(folder=None, format_strings=[]))
    rng = np.random.default_rng(0)
    obs_dim, act_dim = model.observation_space.shape[0], model.action_space.shape[0]
    for _ in range(5000):
        model.replay_buffer.add(rng.standard_normal((1, obs_dim)), rng.standard_normal((1, obs_dim)),
                                rng.uniform(-1, 1, (1, act_dim)), rng.standard_normal(1), np.zeros(1), [{}])
    return as_it_comes(lambda: model.train(gradient_steps=UPDATES_PER_CALL, batch_size=100))


def sb3_training(algo, untimed_steps):
    """SB3's own training loop, continued ``steps`` at a time: ``train(steps)`` returns its CPU ms per step.

    The model first learns ``untimed_steps`` steps (the first WARMUP of them random), so that the timed steps
    come from the same stage of training as the timed half of ``bench_off_policy.py``'s runs: SB3 slows down
    as it trains (denormal numbers build up in its optimizer states).
    """
    model = make_sb3_model(algo, warmup=WARMUP, update_every=50)
    learn = as_it_comes(model.learn)
    learn(total_timesteps=untimed_steps)

    def train(steps):
        start = time.thread_time()
        learn(total_timesteps=steps, reset_num_timesteps=False)
        return (time.thread_time() - start) / steps * 1e3

    return train


def recorded(step, operators=MATRIX_PRODUCTS):
    """The calls of ``operators`` that one call of ``step`` makes (after a warm-up call)."""
    step()
    recorder = RecordOperators(operators)
    with recorder:
        step()
    return recorder.calls


def env_step_ms(env, steps):
    """CPU ms of one raw ``env.step`` of ``env`` (Hopper-v5) with random actions (resets not counted)."""
    actions = [env.action_space.sample() for _ in range(steps)]
    spent = 0.0
    for action in actions:
        start = time.thread_time()
        _, _, terminated, truncated, _ = env.step(action)
        spent += time.thread_time() - start
        if terminated or truncated:
            env.reset()
    return spent / steps * 1e3


def measure(algo, blocks, steps):
    variants = {}
    for name, make in (("ours", ours), ("SB3", sb3)):
        step = make(algo)
        calls = recorded(step)
        products, gflop = replay(calls)
        variants[name] = step
        variants[name + ", products only"] = products
        print("%s %s: %d matrix products per update, %.3f GFLOP" % (algo.upper(), name, len(calls) // UPDATES_PER_CALL,
                                                                  gflop / UPDATES_PER_CALL))
        if name == "ours":
            memory_bound = recorded(step, (ADAM_STEP, POLYAK))
            assert memory_bound, "no Adam step or polyak averaging recorded: have their operators changed?"
            variants["ours, products, Adam and polyak"] = replay(calls + memory_bound)[0]
    sb3_train = sb3_training(algo, untimed_steps=steps)
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    env.action_space.seed(0)
    chunk = max(50, steps // blocks // 50 * 50)      # whole update rounds of 50 steps
    times = {name: [] for name in list(variants) + ["SB3 training loop, per step", "raw env.step"]}
    for _ in range(blocks):
        for name, step in variants.items():
            for _ in range(2):
                step()
            start = time.thread_time()
            for _ in range(5):
                step()
            times[name].append((time.thread_time() - start) / (5 * UPDATES_PER_CALL) * 1e3)
        times["SB3 training loop, per step"].append(sb3_train(chunk))
        times["raw env.step"].append(env_step_ms(env, steps=500))
    ms = {name: statistics.median(values) for name, values in times.items()}
    print("%s, CPU ms per update (per step for the last two; medians of %d blocks): %s" % (
        algo.upper(), blocks, ", ".join("%s %.2f" % item for item in ms.items())))
    # Per training step (one update per step, as in bench_off_policy.py): SB3's whole step against the least
    # any implementation must spend, the products of one update and one raw environment step.
    def per_step_ceiling(floor):
        return statistics.median(sb3_step / (least + env) for sb3_step, least, env in zip(
            times["SB3 training loop, per step"], times[floor], times["raw env.step"]))
    print("%s: ratio of updates now SB3 / ours %.2fx; products-only ceiling SB3 / (ours, products only) %.2fx; "
          "the products are %.0f %% of our update and %.0f %% of SB3's; ceiling on the per-step CPU-time ratio, "
          "SB3's training loop (%d steps a block, after %d untimed) / (our products + raw env.step): %.2fx, "
          "/ (our products, Adam and polyak kernels + raw env.step): %.2fx (medians of blocks); load average %s" % (
              algo.upper(), ms["SB3"] / ms["ours"], ms["SB3"] / ms["ours, products only"],
              100 * ms["ours, products only"] / ms["ours"], 100 * ms["SB3, products only"] / ms["SB3"],
              chunk, steps, per_step_ceiling("ours, products only"), per_step_ceiling("ours, products, Adam and polyak"),
              " ".join("%.2f" % x for x in os.getloadavg())))
    return ms


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algos", nargs="+", choices=["sac", "td3", "ddpg"], default=["sac", "td3", "ddpg"])
    parser.add_argument("--blocks", type=int, default=12, help="blocks of 5 calls (10 updates) per variant")
    parser.add_argument("--steps", type=int, default=3000, help="SB3 training steps timed, in one chunk per block, "
                        "after as many untimed ones (the first 1000 random), as in bench_off_policy.py")
    args = parser.parse_args()
    torch.set_num_threads(1)
    with off_policy.denormals_flushed_to_zero():
        for algo in args.algos:
            measure(algo, args.blocks, args.steps)


if __name__ == "__main__":
    main()
