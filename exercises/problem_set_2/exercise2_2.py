"""Exercise 2.2: a silent bug in DDPG.

Runs DDPG with the correct actor-critic and with a bugged one, three seeds each, then plots both::

    python exercises/problem_set_2/exercise2_2.py              # CPU-sized: Pendulum-v1, a few minutes
    python exercises/problem_set_2/exercise2_2.py --full       # Spinning Up's setting: HalfCheetah-v5
    python exercises/problem_set_2/exercise2_2.py --plot_only  # plot runs you already have

The bugged version trains the very same DDPG code; only the way it builds its networks differs. Without
reading ``spinup_lite/algos/ddpg/core.py``, find the bug in ``BuggedActorCritic`` below and explain how it
breaks learning. Hint: look at ``compute_loss_q`` in ``spinup_lite/algos/ddpg/ddpg.py`` and think about the
*shapes* of every tensor in the Bellman backup. Bonus: is there a hyperparameter setting that hides the bug?
There are no automatic checks; compare your findings with the solution page.
"""
import argparse
import os

import torch
import torch.nn as nn

from spinup_lite.algos.ddpg.core import mlp  # a plain stack of linear layers (the bug is not in it)

EXERCISE = "2.2"

SETTINGS = {
    # name: (environment, epochs, steps per epoch, start steps, hidden sizes)
    "small": ("Pendulum-v1", 8, 2000, 2000, (128, 128)),
    "full": ("HalfCheetah-v5", 50, 5000, 10000, (400, 300)),
}
SEEDS = [0, 10, 20]


class BuggedActor(nn.Module):
    def __init__(self, obs_dim, act_dim, hidden_sizes, activation, act_limit):
        super().__init__()
        self.pi = mlp([obs_dim] + list(hidden_sizes) + [act_dim], activation, nn.Tanh)
        self.register_buffer("act_limit", torch.as_tensor(act_limit, dtype=torch.float32), persistent=False)

    def forward(self, obs):
        return self.act_limit * self.pi(obs)


class BuggedQFunction(nn.Module):
    def __init__(self, obs_dim, act_dim, hidden_sizes, activation):
        super().__init__()
        self.q = mlp([obs_dim + act_dim] + list(hidden_sizes) + [1], activation)

    def forward(self, obs, act):
        return self.q(torch.cat([obs, act], dim=-1))


class BuggedActorCritic(nn.Module):
    """An actor-critic for ``spinup_lite.ddpg`` with a bug in it. Where?"""

    def __init__(self, observation_space, action_space, hidden_sizes=(400, 300), activation=nn.ReLU):
        super().__init__()
        obs_dim, act_dim = observation_space.shape[0], action_space.shape[0]
        self.pi = BuggedActor(obs_dim, act_dim, hidden_sizes, activation, action_space.high)
        self.q = BuggedQFunction(obs_dim, act_dim, hidden_sizes, activation)

    def act(self, obs, deterministic=False):
        with torch.no_grad():
            return self.pi(obs).numpy()


def run_experiment(setting="small", data_dir=None, seeds=SEEDS):
    """Train DDPG with the correct and with the bugged actor-critic, ``len(seeds)`` seeds each."""
    from spinup_lite import ddpg
    from spinup_lite.algos.ddpg.core import MLPActorCritic
    from spinup_lite.utils.run_utils import ExperimentGrid

    env_name, epochs, steps, start_steps, hidden = SETTINGS[setting]
    for label, actor_critic in (("correct", MLPActorCritic), ("bugged", BuggedActorCritic)):
        grid = ExperimentGrid(name="ex2-2_" + label)
        grid.add("env_name", env_name, "", True)
        grid.add("actor_critic", actor_critic)
        grid.add("ac_kwargs:hidden_sizes", hidden)
        grid.add("seed", list(seeds))
        grid.add("epochs", epochs)
        grid.add("steps_per_epoch", steps)
        grid.add("start_steps", start_steps)
        # spinup_lite's DDPG refuses a [B, 1] Q-value in its loss, which would stop the bugged run at its
        # first update. Switch that guard off here, so the bug does what it did in Spinning Up: nothing loud.
        guard = os.environ.get("SPINUP_LITE_SHAPE_CHECKS")
        os.environ["SPINUP_LITE_SHAPE_CHECKS"] = "0" if label == "bugged" else "1"
        try:
            grid.run(ddpg, data_dir=data_dir)
        finally:
            if guard is None:
                os.environ.pop("SPINUP_LITE_SHAPE_CHECKS")
            else:
                os.environ["SPINUP_LITE_SHAPE_CHECKS"] = guard


def plot(data_dir, save=None):
    from spinup_lite.user_config import DEFAULT_DATA_DIR
    from spinup_lite.utils.plot import make_plots

    root = data_dir or DEFAULT_DATA_DIR
    return make_plots([os.path.join(root, "ex2-2_correct"), os.path.join(root, "ex2-2_bugged")],
                      legend=["correct", "bugged"], values=["Performance"], save=save)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true", help="Spinning Up's setting (HalfCheetah-v5)")
    parser.add_argument("--data_dir", default=None, help="where the runs go (default: spinup_lite's data folder)")
    parser.add_argument("--plot_only", action="store_true", help="skip training, plot existing runs")
    parser.add_argument("--save", default=None, help="save the plot to this file instead of showing it")
    args = parser.parse_args(argv)
    if not args.plot_only:
        run_experiment("full" if args.full else "small", args.data_dir)
    plot(args.data_dir, save=args.save)
    if args.save is None:
        import matplotlib.pyplot as plt
        plt.show()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
