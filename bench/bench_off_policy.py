"""Throughput of spinup_lite's SAC and TD3 against stable-baselines3, with matched settings.

    python bench/bench_off_policy.py                      # SAC and TD3, Hopper-v5, 3000 measured steps
    python bench/bench_off_policy.py --algos sac --steps 5000 --threads 2 --repeats 2
    python bench/bench_off_policy.py --repeats 3 --sb3-ftz         # also SB3 with denormals flushed
    python bench/bench_off_policy.py --algos ddpg --threads 2      # DDPG, two torch threads
    python bench/bench_off_policy.py --learning-check 20000 --before /tmp/old   # same-seed SAC, two versions

What is measured: environment steps per second *including the gradient updates*, on Hopper-v5 with (400, 300)
networks, batch 100, a 1M replay buffer, ``update_every=50`` (50 updates every 50 steps; SB3:
``train_freq=50, gradient_steps=50``) and ``--warmup`` random steps before learning starts
(``start_steps`` / ``learning_starts``). Each run takes ``2 * steps`` steps (``steps >= warmup``) and the
second half is timed, so the window has updates throughout and no set-up cost. spinup_lite is timed from its
own progress rows (the Time column of epoch 2 minus epoch 1, test episodes switched off; its per-epoch logging
and checkpoint are inside the window); SB3 is timed with a callback at the same two steps. Both also report the
CPU time of the process over the same window (``time.process_time``), which is less disturbed than wall-clock
time when other programs share the machine (with one thread; with more it adds up the threads).

spinup_lite runs its updates with denormal floats flushed to zero (see
``off_policy.denormals_flushed_to_zero``); SB3 does not. ``--sb3-ftz`` adds a third configuration, SB3 with
the same setting, so the share of the speed-up that comes from this one setting can be read off.

Each configuration runs in a fresh subprocess, one after the other, with the same ``torch.set_num_threads``.
Then, in the same process, one gradient update is timed in isolation (the real ``update`` of the training
run, on its real buffer), which gives the compute bound: steps/s can be at most ``1 / update_time`` with one
update per step. Finally, peak memory: the resident set size of the spinup_lite run, and of a 1M buffer
filled completely plus a checkpoint of it (which also times writing that checkpoint).

Requires the benchmark-only packages in ``bench/requirements.txt`` (stable-baselines3). The package itself
never imports them.
"""
import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ENV_ID = "Hopper-v5"
HIDDEN = (400, 300)


def peak_rss_mb():
    """Peak resident set size of this process so far, in MB (Linux reports ru_maxrss in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def time_isolated(fn, n):
    """``(wall-clock, CPU)`` seconds per call of ``fn``: medians of five rounds of ``n // 5`` calls each, after a
    few warm-up calls. CPU time is that of the whole process (all its threads), which a busy machine disturbs
    less than wall-clock time."""
    for _ in range(5):
        fn()
    walls, cpus = [], []
    for _ in range(5):
        start, cpu_start = time.perf_counter(), time.process_time()
        for _ in range(max(1, n // 5)):
            fn()
        walls.append((time.perf_counter() - start) / max(1, n // 5))
        cpus.append((time.process_time() - cpu_start) / max(1, n // 5))
    return statistics.median(walls), statistics.median(cpus)


# ----------------------------------------------------------------------------------------------------------
# One measurement per subprocess.
# ----------------------------------------------------------------------------------------------------------

def run_spinup_lite(algo, steps, warmup, update_every):
    import gymnasium as gym

    import spinup_lite
    from spinup_lite.algos import off_policy

    # Keep hold of the real update function and buffer of the run, to time one update in isolation after it.
    captured, cpu_marks = {}, []
    real_train_loop = off_policy.train_loop

    def capturing_train_loop(env, test_env, logger, replay_buffer, get_action, update, *args, **kwargs):
        captured.update(update=update, buffer=replay_buffer, logger=logger)
        # CPU seconds of this process at the end of each epoch, next to the wall-clock Time column.
        real_dump = logger.dump_tabular

        def timed_dump():
            real_dump()
            cpu_marks.append(time.process_time())

        logger.dump_tabular = timed_dump
        return real_train_loop(env, test_env, logger, replay_buffer, get_action, update, *args, **kwargs)

    off_policy.train_loop = capturing_train_loop
    out_dir = tempfile.mkdtemp(prefix="bench_%s_" % algo)
    getattr(spinup_lite, algo)(lambda: gym.make(ENV_ID), ac_kwargs=dict(hidden_sizes=HIDDEN), seed=0,
                               steps_per_epoch=steps, epochs=2, start_steps=warmup, batch_size=100,
                               replay_size=int(1e6), num_test_episodes=0, update_every=update_every,
                               logger_kwargs=dict(output_dir=out_dir))
    with open(os.path.join(out_dir, "progress.txt")) as f:
        header, *rows = [line.rstrip("\n").split("\t") for line in f]
    times = [float(row[header.index("Time")]) for row in rows]
    window = times[1] - times[0]

    update, buffer, logger = captured["update"], captured["buffer"], captured["logger"]
    counter = iter(range(10 ** 9))
    with off_policy.denormals_flushed_to_zero():    # as train_loop runs its updates
        update_time, update_cpu = time_isolated(lambda: update(buffer.sample_batch(100), next(counter)), 200)
    logger.epoch_dict.clear()
    return dict(steps_per_s=steps / window, cpu_ms_per_step=(cpu_marks[1] - cpu_marks[0]) / steps * 1e3,
                update_ms=update_time * 1e3, update_cpu_ms=update_cpu * 1e3, peak_rss_mb=peak_rss_mb())


def sb3_step_timer(marks):
    """An SB3 callback that records ``(wall-clock, CPU)`` seconds in ``.times[step]`` when the run's step count
    reaches each of ``marks`` (bench_dqn.py uses it too)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class StepTimer(BaseCallback):
        def __init__(self):
            super().__init__()
            self.times = {}

        def _on_step(self):
            if self.num_timesteps in marks:
                self.times[self.num_timesteps] = (time.perf_counter(), time.process_time())
            return True

    return StepTimer()


def make_sb3_model(algo, warmup, update_every):
    """SB3's SAC, TD3 or DDPG on Hopper-v5 with the settings spinup_lite is run with here (see the docstring)."""
    import gymnasium as gym
    import numpy as np
    from stable_baselines3 import DDPG, SAC, TD3
    from stable_baselines3.common.noise import NormalActionNoise

    env = gym.make(ENV_ID)
    common = dict(learning_rate=1e-3, buffer_size=int(1e6), learning_starts=warmup, batch_size=100, tau=0.005,
                  gamma=0.99, train_freq=update_every, gradient_steps=update_every,
                  policy_kwargs=dict(net_arch=list(HIDDEN)), device="cpu", seed=0, verbose=0)
    if algo == "sac":
        return SAC("MlpPolicy", env, ent_coef=0.2, **common)
    act_dim = env.action_space.shape[0]
    noise = NormalActionNoise(np.zeros(act_dim), 0.1 * np.ones(act_dim))
    if algo == "td3":
        return TD3("MlpPolicy", env, action_noise=noise, policy_delay=2, target_policy_noise=0.2,
                   target_noise_clip=0.5, **common)
    return DDPG("MlpPolicy", env, action_noise=noise, **common)


def run_sb3(algo, steps, warmup, update_every, flush_denormal=False):
    import torch

    model = make_sb3_model(algo, warmup, update_every)
    if flush_denormal:
        # Optional: give SB3 the same denormal flushing that spinup_lite's train_loop uses (SB3 does not).
        torch.set_flush_denormal(True)
    timer = sb3_step_timer({steps, 2 * steps})
    model.learn(total_timesteps=2 * steps, callback=timer)
    (wall_1, cpu_1), (wall_2, cpu_2) = timer.times[steps], timer.times[2 * steps]
    # One gradient step of SB3 in isolation, the same way.
    update_time, update_cpu = time_isolated(lambda: model.train(gradient_steps=1, batch_size=100), 200)
    return dict(steps_per_s=steps / (wall_2 - wall_1), cpu_ms_per_step=(cpu_2 - cpu_1) / steps * 1e3,
                update_ms=update_time * 1e3, update_cpu_ms=update_cpu * 1e3, peak_rss_mb=peak_rss_mb())


def full_buffer_memory():
    """Peak RSS with a completely filled 1M Hopper buffer and SAC's networks, and the checkpoint write time."""
    import gymnasium as gym
    import numpy as np
    import torch

    from spinup_lite.algos import off_policy
    from spinup_lite.algos.sac import core
    from spinup_lite.utils.logx import EpochLogger

    env = gym.make(ENV_ID)
    ac = core.MLPActorCritic(env.observation_space, env.action_space, hidden_sizes=HIDDEN)
    rss_before = peak_rss_mb()
    buf = off_policy.ReplayBuffer(11, 3, int(1e6))
    rng = np.random.default_rng(0)
    for name in ("obs_buf", "obs2_buf", "act_buf", "rew_buf", "done_buf"):   # touch every page
        arr = getattr(buf, name)
        arr[...] = rng.standard_normal(arr.shape, dtype=np.float32)
    buf.size, buf.ptr = buf.max_size, 0
    with tempfile.TemporaryDirectory() as out_dir:
        logger = EpochLogger(output_dir=out_dir)
        start = time.perf_counter()
        logger.save_checkpoint(dict(epoch=1, ac=ac.state_dict(), replay_buffer=buf.state_dict()))
        seconds = time.perf_counter() - start
        size_mb = os.path.getsize(os.path.join(out_dir, "pyt_save", "checkpoint.pt")) / 1e6
    return dict(peak_rss_mb=peak_rss_mb(), rss_before_buffer_mb=rss_before, checkpoint_s=seconds,
                checkpoint_mb=size_mb)


def learning_run(steps, start_steps):
    """SAC on Hopper-v5, seed 0, default networks and settings, for ``steps`` steps in four epochs.

    Learning starts after ``start_steps`` steps in both the old code (whose warm-up ran no updates) and the new
    (``update_after=start_steps``), so two versions of the package run the same schedule and can be compared
    row by row. Returns the progress rows (Epoch, AverageEpRet, AverageTestEpRet, AverageLossQ, ...).
    """
    import inspect

    import gymnasium as gym

    import spinup_lite

    out_dir = tempfile.mkdtemp(prefix="bench_learning_")
    kwargs = dict(seed=0, steps_per_epoch=steps // 4, epochs=4, start_steps=start_steps, num_test_episodes=5,
                  logger_kwargs=dict(output_dir=out_dir))
    if "update_after" in inspect.signature(spinup_lite.sac).parameters:
        kwargs["update_after"] = start_steps
    start = time.time()
    spinup_lite.sac(lambda: gym.make(ENV_ID), **kwargs)
    with open(os.path.join(out_dir, "progress.txt")) as f:
        header, *rows = [line.rstrip("\n").split("\t") for line in f]
    keep = ("Epoch", "AverageEpRet", "AverageTestEpRet", "LossQ", "LossPi")
    return dict(rows=[{key: row[header.index(key)] for key in keep} for row in rows],
                seconds=time.time() - start, package=os.path.dirname(spinup_lite.__file__))


def child_main(args):
    import torch
    torch.set_num_threads(args.threads)
    if args.child == "memory":
        result = full_buffer_memory()
    elif args.child == "learning":
        result = learning_run(args.learning_check, args.warmup)
    else:
        lib, algo = args.child.split(":")
        if lib == "spinup_lite":
            result = run_spinup_lite(algo, args.steps, args.warmup, args.update_every)
        else:
            result = run_sb3(algo, args.steps, args.warmup, args.update_every, lib == "sb3+ftz")
    print("RESULT " + json.dumps(result))


def run_child(args, what, package_root=None):
    cmd = [sys.executable, os.path.abspath(__file__), "--child", what, "--steps", str(args.steps),
           "--warmup", str(args.warmup), "--update-every", str(args.update_every), "--threads", str(args.threads),
           "--learning-check", str(args.learning_check)]
    root = package_root or os.path.dirname(HERE)
    env = dict(os.environ, PYTHONPATH=root + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
    if proc.returncode != 0 or not lines:
        sys.exit("%s failed:\n%s" % (what, proc.stderr[-3000:]))
    return json.loads(lines[-1][len("RESULT "):])


def learning_check(args):
    """Run :func:`learning_run` with each package and print the rows side by side."""
    print("SAC on %s, seed 0, %d steps in 4 epochs, learning starts after %d steps; load average %s"
          % (ENV_ID, args.learning_check, args.warmup, " ".join("%.2f" % x for x in os.getloadavg())))
    roots = ([("before", os.path.abspath(args.before))] if args.before else []) + [("this", None)]
    results = {name: run_child(args, "learning", root) for name, root in roots}
    for name, result in results.items():
        print("%-6s %s (%.0f s)" % (name, result["package"], result["seconds"]))
        for row in result["rows"]:
            print("       " + "  ".join("%s %s" % item for item in row.items()))
    if args.before:
        same = results["before"]["rows"] == results["this"]["rows"]
        print("identical rows: %s" % ("yes" if same else "no (compare the returns above: within noise?)"))
    print("load average at end: %s" % " ".join("%.2f" % x for x in os.getloadavg()))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--algos", nargs="+", default=["sac", "td3"], choices=["sac", "td3", "ddpg"])
    parser.add_argument("--steps", type=int, default=3000, help="timed environment steps (run length 2x)")
    parser.add_argument("--warmup", type=int, default=1000, help="random steps before learning starts")
    parser.add_argument("--update-every", type=int, default=50)
    parser.add_argument("--threads", type=int, default=1, help="torch.set_num_threads for both libraries")
    parser.add_argument("--repeats", type=int, default=1, help="alternate the two libraries this many times")
    parser.add_argument("--sb3-ftz", action="store_true",
                        help="also run SB3 with denormals flushed to zero, as spinup_lite's updates run")
    parser.add_argument("--learning-check", type=int, default=0, metavar="STEPS",
                        help="instead of timing: a SAC run of STEPS steps on Hopper-v5 (seed 0; learning starts "
                             "after --warmup steps), printed per epoch, with this repository's package and, with "
                             "--before, another copy of it")
    parser.add_argument("--before", metavar="ROOT",
                        help="with --learning-check: the root of another copy of the repository (e.g. an older "
                             "commit unpacked with git archive) to run the same way and compare with")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        return child_main(args)
    if args.learning_check:
        return learning_check(args)
    if args.warmup > args.steps:
        parser.error("--warmup must not exceed --steps (the timed window must have updates throughout)")

    print("%s, networks %s, batch 100, buffer 1M, %d updates every %d steps, warm-up %d, %d timed steps, "
          "%d torch thread(s)" % (ENV_ID, HIDDEN, args.update_every, args.update_every, args.warmup,
                                  args.steps, args.threads))
    print("load average at start: %s" % " ".join("%.2f" % x for x in os.getloadavg()))
    libs = ("spinup_lite", "sb3") + (("sb3+ftz",) if args.sb3_ftz else ())
    summary = {}
    for algo in args.algos:
        results = {lib: [] for lib in libs}
        for _ in range(args.repeats):
            for lib in libs:
                results[lib].append(run_child(args, "%s:%s" % (lib, algo)))
        # Medians, not best runs: on a shared machine a lucky run says little. The ratio is also taken run
        # by run (each spinup_lite run against the SB3 run right after it), which cancels slow phases of
        # the machine that hit both, and the median of those paired ratios is reported.
        median = {lib: {key: statistics.median(r[key] for r in rs) for key in rs[0]}
                  for lib, rs in results.items()}
        for lib in libs:
            r = median[lib]
            bound = 1e3 / r["update_ms"]
            runs_per_s = ", ".join("%.1f" % x["steps_per_s"] for x in results[lib])
            runs_cpu = ", ".join("%.2f" % x["cpu_ms_per_step"] for x in results[lib])
            print("%-4s %-12s %7.1f steps/s (runs: %s) | %.2f CPU ms/step (runs: %s) | one update %.2f ms "
                  "(%.2f CPU ms) -> bound %.1f steps/s, reached %3.0f%% | peak RSS %.0f MB"
                  % (algo.upper(), lib, r["steps_per_s"], runs_per_s, r["cpu_ms_per_step"], runs_cpu,
                     r["update_ms"], r["update_cpu_ms"], bound, 100 * r["steps_per_s"] / bound,
                     r["peak_rss_mb"]))
        ratios, cpu_ratios = {}, {}
        for lib in libs[1:]:
            paired = [ours["steps_per_s"] / theirs["steps_per_s"]
                      for ours, theirs in zip(results["spinup_lite"], results[lib])]
            ratios[lib] = statistics.median(paired)
            cpu_ratios[lib] = median[lib]["cpu_ms_per_step"] / median["spinup_lite"]["cpu_ms_per_step"]
            print("%-4s ratio spinup_lite / %s: %.2fx in steps/s (median of paired runs: %s), %.2fx in CPU "
                  "time per step (medians)" % (algo.upper(), lib, ratios[lib],
                                                ", ".join("%.2f" % x for x in paired), cpu_ratios[lib]))
        summary[algo] = dict(median, ratio=ratios["sb3"], cpu_ratio=cpu_ratios["sb3"], runs=results)
    memory = run_child(args, "memory")
    print("Full 1M Hopper buffer + SAC networks: peak RSS %.0f MB (%.0f MB before the buffer); checkpoint "
          "%.0f MB written in %.2f s" % (memory["peak_rss_mb"], memory["rss_before_buffer_mb"],
                                          memory["checkpoint_mb"], memory["checkpoint_s"]))
    summary["full_buffer"] = memory
    print("load average at end: %s" % " ".join("%.2f" % x for x in os.getloadavg()))
    print("JSON " + json.dumps(summary))


if __name__ == "__main__":
    main()
