"""The training side of exercise 1.3: ``spinup_lite.td3`` running a student's target and losses.

The exercise file holds only the three functions a student writes (``compute_target``, ``compute_loss_q``,
``compute_loss_pi``). Training swaps them into the real TD3 (:mod:`spinup_lite.algos.td3.td3`) for the length of
one run, so everything else (networks, replay buffer, exploration noise, delayed policy updates, polyak
averaging, logging) is exactly the code that ``--use_soln`` trains, and the two learning curves compare like
with like.
"""
import argparse
import importlib
import os
from unittest import mock

import torch

# Small and quick, yet a working TD3 learns it within the budget: InvertedPendulum with short episodes.
DEFAULT_SETTINGS = dict(env="InvertedPendulum-v5", epochs=10, steps_per_epoch=5000, hidden_sizes=(128, 128),
                        max_ep_len=150, start_steps=5000)


def train_td3_with(losses, env_fn, **td3_kwargs):
    """Train ``spinup_lite.td3`` with its Bellman target and losses replaced by ``losses``.

    Args:
        losses (tuple): ``(compute_target, compute_loss_q, compute_loss_pi)`` with the signatures of exercise
            1.3's template. The smoothing noise ``epsilon`` (standard normal, ``[B, act_dim]``) is drawn here,
            once per update, and handed to ``compute_target``.
        env_fn (callable): builds the environment, as for ``spinup_lite.td3``.
        **td3_kwargs: any other keyword argument of ``spinup_lite.td3``.

    Returns:
        The trained actor-critic.
    """
    target_fn, loss_q_fn, loss_pi_fn = losses
    td3_module = importlib.import_module("spinup_lite.algos.td3.td3")

    def compute_loss_q(ac, ac_targ, data, gamma, target_noise, noise_clip, act_limit):
        # Same signature as td3's own compute_loss_q, built from the student's two functions.
        epsilon = torch.randn(data["act"].shape)
        target = target_fn(ac_targ, data, gamma, target_noise, noise_clip, act_limit, epsilon)
        return loss_q_fn(ac, data, target)

    with mock.patch.object(td3_module, "compute_loss_q", compute_loss_q), \
            mock.patch.object(td3_module, "compute_loss_pi", loss_pi_fn):
        return td3_module.td3(env_fn, **td3_kwargs)


def exercise1_3_main(path, losses, argv=None):
    """Command line of exercise 1.3's file: grade the three functions, then train with them if they pass.

    Args:
        path (str): the exercise (or solution) file, graded as a submission.
        losses (tuple): its ``(compute_target, compute_loss_q, compute_loss_pi)``.
        argv (list of str or None): command-line arguments (None: ``sys.argv[1:]``).

    Returns:
        int: the exit code, 0 when training ran, 1 when a check failed.
    """
    parser = argparse.ArgumentParser(description="Exercise 1.3: train TD3 with your target and losses.")
    parser.add_argument("--env", default=DEFAULT_SETTINGS["env"])
    parser.add_argument("--epochs", type=int, default=DEFAULT_SETTINGS["epochs"])
    parser.add_argument("--steps_per_epoch", type=int, default=DEFAULT_SETTINGS["steps_per_epoch"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--use_soln", action="store_true", help="train spinup_lite.td3 instead of your code")
    parser.add_argument("--data_dir", default=None, help="where runs go (default: spinup_lite's data folder)")
    args = parser.parse_args(argv)

    import gymnasium as gym

    import spinup_lite
    from spinup_lite.grade import grade_file
    from spinup_lite.utils.run_utils import setup_logger_kwargs

    torch.set_num_threads(1)
    exp_name = "ex1-3_%s_%s" % ("soln" if args.use_soln else "yours", args.env)
    settings = dict(ac_kwargs=dict(hidden_sizes=DEFAULT_SETTINGS["hidden_sizes"]), seed=args.seed,
                    steps_per_epoch=args.steps_per_epoch, epochs=args.epochs,
                    max_ep_len=DEFAULT_SETTINGS["max_ep_len"], start_steps=DEFAULT_SETTINGS["start_steps"],
                    save_freq=args.epochs, logger_kwargs=setup_logger_kwargs(exp_name, args.seed, args.data_dir))
    env_fn = lambda: gym.make(args.env)  # noqa: E731
    if args.use_soln:
        spinup_lite.td3(env_fn, **settings)
        return 0
    report = grade_file(os.path.abspath(path))
    print(report.text())
    if not report.full_marks:
        print("Fix the failing checks above before training (or run with --use_soln to see the reference).")
        return 1
    train_td3_with(losses, env_fn, **settings)
    return 0
