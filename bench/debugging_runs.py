"""The debugging atlas's bug-signature runs (committed under book/data/debugging/).

    python bench/debugging_runs.py            # every run that is not finished yet (about 30 min on one core)
    python bench/debugging_runs.py --seeds 0 10   # also seed 10 for SAC (about 20 min more)
    python bench/debugging_runs.py --list     # the runs and their settings

Each run trains a healthy algorithm with exactly one bug switch of :mod:`spinup_lite.debug.bugs` turned on
(or none, for the healthy reference), on a budget small enough for one CPU core:

* on-policy: PPO on CartPole-v1, 15 epochs of 2000 steps (30000 steps), default networks;
* off-policy: SAC on InvertedPendulum-v5, 8 epochs of 2000 steps (16000 steps), networks (64, 64), random
  actions for the first 2000 steps, updates from step 1000, episodes cut at 200 steps (so that the
  time-limit bug has cuts to get wrong), 3 test episodes per epoch.

Seeds 0 and 10 for PPO; seed 0 only for SAC, whose runs cost about ten times as much on a shared two-core
machine (``--seeds 0 10`` adds more). A run goes to ``book/data/debugging/NAME/NAME_sSEED`` and keeps only ``progress.txt``,
``config.json`` and ``bug.json`` (the switch it ran with); a finished run (one progress row per epoch) is
skipped, so the script can be stopped and started again.
"""
import argparse
import json
import os
import shutil
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
DATA_DIR = os.path.join(REPO, "book", "data", "debugging")
KEEP = ("progress.txt", "config.json", "bug.json")
SEEDS = {"ppo": (0, 10), "sac": (0,)}   # algorithm -> seeds of the committed runs

ON_POLICY = dict(algo="ppo", env_id="CartPole-v1", kwargs=dict(steps_per_epoch=2000, epochs=15))
OFF_POLICY = dict(algo="sac", env_id="InvertedPendulum-v5",
                  kwargs=dict(steps_per_epoch=2000, epochs=8, start_steps=2000, update_after=1000,
                              max_ep_len=200, num_test_episodes=3, ac_kwargs=dict(hidden_sizes=(64, 64))))

# run name -> (family settings, bug switch or None). Healthy references first, so a stopped script has them.
RUNS = {
    "ppo_healthy": (ON_POLICY, None),
    "sac_healthy": (OFF_POLICY, None),
    "ppo_advantage_sign_flipped": (ON_POLICY, "advantage_sign_flipped"),
    "ppo_advantage_not_normalized": (ON_POLICY, "advantage_not_normalized"),
    "ppo_learning_rate_x100": (ON_POLICY, "learning_rate_x100"),
    "sac_done_ignored": (OFF_POLICY, "done_ignored"),
    "sac_truncation_as_terminal": (OFF_POLICY, "truncation_as_terminal"),
    "sac_target_network_frozen": (OFF_POLICY, "target_network_frozen"),
    "sac_q_not_squeezed": (OFF_POLICY, "q_not_squeezed"),
    "sac_log_std_unclamped": (OFF_POLICY, "log_std_unclamped"),
}


def finished(run_dir, epochs):
    """True if ``run_dir/progress.txt`` has a row for every epoch."""
    path = os.path.join(run_dir, "progress.txt")
    if not os.path.isfile(path):
        return False
    with open(path) as f:
        return len(f.read().strip().splitlines()) - 1 >= epochs


def keep_only_small_files(run_dir):
    """Delete everything in ``run_dir`` but the files the page reads (no models, checkpoints or locks)."""
    for name in os.listdir(run_dir):
        path = os.path.join(run_dir, name)
        if os.path.isdir(path):
            shutil.rmtree(path)
        elif name not in KEEP:
            os.remove(path)


def train(name, seed):
    """Train run ``name`` with ``seed`` (its bug switched on) and keep its small files."""
    import gymnasium as gym

    import spinup_lite
    from spinup_lite.debug import bugs

    family, bug = RUNS[name]
    run_dir = os.path.join(DATA_DIR, name, "%s_s%d" % (name, seed))
    if finished(run_dir, family["kwargs"]["epochs"]):
        return
    shutil.rmtree(run_dir, ignore_errors=True)
    os.makedirs(run_dir)
    with open(os.path.join(run_dir, "bug.json"), "w") as f:
        json.dump({"bug": bug, "algo": family["algo"], "env_id": family["env_id"]}, f)
    fn = getattr(spinup_lite, family["algo"])
    with bugs.switched_on(*([bug] if bug else [])):
        fn(lambda: gym.make(family["env_id"]), seed=seed, logger_kwargs=dict(output_dir=run_dir, exp_name=name),
           **family["kwargs"])
    keep_only_small_files(run_dir)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--list", action="store_true", help="print the runs and stop")
    parser.add_argument("--only", nargs="*", default=None, help="run only these names")
    parser.add_argument("--seeds", nargs="*", type=int, default=None, help="these seeds for every run")
    args = parser.parse_args(argv)
    if args.list:
        for name, (family, bug) in RUNS.items():
            print("%-30s %s %s bug=%s %s" % (name, family["algo"], family["env_id"], bug, family["kwargs"]))
        return 0
    import torch
    torch.set_num_threads(1)
    for seed in sorted({seed for seeds in SEEDS.values() for seed in seeds} | set(args.seeds or ())):
        for name, (family, _) in RUNS.items():
            seeds = args.seeds if args.seeds is not None else SEEDS[family["algo"]]
            if seed in seeds and (args.only is None or name in args.only):
                train(name, seed)
    return 0


if __name__ == "__main__":
    sys.path.insert(0, REPO)
    sys.exit(main())
