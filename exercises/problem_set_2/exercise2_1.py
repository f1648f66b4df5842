"""Exercise 2.1: how much does fitting the value function matter in TRPO?

Runs TRPO with ``train_v_iters=0`` (the value function is never trained, so the advantage estimates use a
random V) and with ``train_v_iters=80`` (the default), three seeds each, then plots the learning curves::

    python exercises/problem_set_2/exercise2_1.py              # CPU-sized: Hopper-v5, 60 epochs, ~10 min
    python exercises/problem_set_2/exercise2_1.py --full       # Spinning Up's: Hopper-v5, 250 epochs, ~40 min
    python exercises/problem_set_2/exercise2_1.py --plot_only  # plot runs you already have

The full version is the same as the command line

    python -m spinup_lite.run trpo --env Hopper-v5 --train_v_iters[v] 0 80 --exp_name ex2-1 \\
        --epochs 250 --steps_per_epoch 4000 --seed 0 10 20 --dt

and takes 4 to 7 minutes per run on one CPU core (we measured 50 to 100 seconds per 60 epochs). What do you
see? There are no automatic checks; compare your plot with the solution page.
"""
import argparse
import os

EXERCISE = "2.1"

SETTINGS = {
    # name: (environment, epochs, steps per epoch)
    "small": ("Hopper-v5", 60, 4000),
    "full": ("Hopper-v5", 250, 4000),
}
SEEDS = [0, 10, 20]


def run_experiment(env_name, epochs, steps_per_epoch, data_dir=None, exp_name="ex2-1", seeds=SEEDS):
    """Run the 2 x len(seeds) TRPO runs, one after the other; results go to ``data_dir/exp_name_.../``."""
    from spinup_lite import trpo
    from spinup_lite.utils.run_utils import ExperimentGrid

    grid = ExperimentGrid(name=exp_name)
    grid.add("env_name", env_name, "", True)
    grid.add("train_v_iters", [0, 80], "v", True)
    grid.add("seed", list(seeds))
    grid.add("epochs", epochs)
    grid.add("steps_per_epoch", steps_per_epoch)
    grid.run(trpo, data_dir=data_dir)


def plot(data_dir, exp_name="ex2-1", save=None):
    """Learning curves of both settings (mean and spread over the seeds); returns the matplotlib figures."""
    from spinup_lite.utils.plot import make_plots
    from spinup_lite.user_config import DEFAULT_DATA_DIR

    prefix = os.path.join(data_dir or DEFAULT_DATA_DIR, exp_name)
    return make_plots([prefix], values=["Performance"], smooth=1, save=save)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true", help="Spinning Up's setting (Hopper-v5, 250 epochs)")
    parser.add_argument("--data_dir", default=None, help="where the runs go (default: spinup_lite's data folder)")
    parser.add_argument("--plot_only", action="store_true", help="skip training, plot existing runs")
    parser.add_argument("--save", default=None, help="save the plot to this file instead of showing it")
    args = parser.parse_args(argv)
    env_name, epochs, steps = SETTINGS["full" if args.full else "small"]
    if not args.plot_only:
        run_experiment(env_name, epochs, steps, args.data_dir)
    plot(args.data_dir, save=args.save)
    if args.save is None:
        import matplotlib.pyplot as plt
        plt.show()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
