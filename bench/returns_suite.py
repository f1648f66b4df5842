"""The returns benchmark: the six algorithms on five MuJoCo tasks, several seeds, at a named budget.

    python bench/returns_suite.py --budget course --workers 2       # 90 runs on this machine, 2 at a time
    python bench/returns_suite.py --budget course --status          # where every run stands; starts nothing
    python bench/returns_suite.py --budget course --algos ppo sac --envs Hopper-v5 --seeds 0
    python bench/returns_suite.py --budget full --backend ray --ray-address auto   # on a Ray cluster
    python bench/returns_suite.py --budget smoke                    # every algorithm, briefly, on Hopper-v5
    git add $(python bench/returns_suite.py --budget course --finished-files)   # commit the finished runs

The experiment is the one of Spinning Up's benchmark page: on-policy algorithms (VPG, TRPO, PPO) with
(64, 32) tanh networks and 4000 environment steps per epoch, their performance being the average return
of the training episodes of each epoch (``AverageEpRet``); off-policy algorithms (DDPG, TD3, SAC) with
(400, 300) ReLU networks and minibatches of 100, their performance being the average return of 10
deterministic test episodes every 10,000 steps (``steps_per_epoch=10000, num_test_episodes=10``,
``AverageTestEpRet``). Every other argument keeps its default. The budgets:

* ``course``: 500k steps on-policy, 100k off-policy, 3 seeds each; sized to finish on a 2-core machine in
  hours, not days (bench/README.md gives its measured cost).
* ``full``: the published experiment, 3M steps, 3 seeds on-policy and 10 off-policy.
* ``smoke``: 2 epochs of 200 steps, one seed, Hopper-v5, with a short random warm-up off-policy; for tests.
* ``zoo``: DQN on four discrete-action tasks at the RL Zoo's budgets and tuned settings (``ZOO_DQN``), 5 seeds
  (SB3's DQN, ``bench/sb3_returns.py --budget zoo``: 3), results in ``book/data/bench/zoo/``; ``zoo-smoke``
  runs it for 2 epochs of 200 steps on CartPole-v1.

The runs go through :func:`spinup_lite.utils.run_utils.run_grids` (an ExperimentGrid per task and family of
algorithms, task after task, so that a suite stopped part-way has finished whole tasks), incrementally: stop
the command at any point and run it again to carry on. Finished runs are skipped, interrupted runs continue
from their last checkpoint (as ``python -m spinup_lite.run --resume`` does), and runs that another process is
training are left alone. Results go to ``book/data/bench/course/`` for the course budget (git keeps each run's
progress.txt and config.json, so the book plots them and a fresh clone skips the finished runs) and to
``data/bench/<budget>/`` for the others, in the usual run folders (``ALGO_ENV/ALGO_ENV_sSEED/``). Each
training process uses one torch thread unless ``OMP_NUM_THREADS`` says otherwise.
"""
import argparse
import os
import os.path as osp
import sys

HERE = osp.dirname(osp.abspath(__file__))
REPO = osp.dirname(HERE)
if REPO not in sys.path:
    sys.path.insert(0, REPO)   # run from a checkout without installing the package

ENVS = ("HalfCheetah-v5", "Hopper-v5", "Walker2d-v5", "Swimmer-v5", "Ant-v5")
# The discrete-control tasks of the RL Zoo's DQN table (the ``zoo`` budget); LunarLander-v3 where the Zoo ran
# v2, which Gymnasium 1.0 removed (see ZOO_DQN).
DISCRETE_ENVS = ("CartPole-v1", "Acrobot-v1", "LunarLander-v3", "MountainCar-v0")
ON_POLICY, OFF_POLICY, DISCRETE = "on_policy", "off_policy", "discrete"
# The MuJoCo suite's families (the course and full budgets); DQN, for discrete actions, runs in the zoo budget.
FAMILIES = {ON_POLICY: ("vpg", "trpo", "ppo"), OFF_POLICY: ("ddpg", "td3", "sac")}
DISCRETE_FAMILIES = {DISCRETE: ("dqn",)}
# The metric each family is judged by, a column of progress.txt.
METRIC = {ON_POLICY: "AverageEpRet", OFF_POLICY: "AverageTestEpRet", DISCRETE: "AverageTestEpRet"}

# The benchmark's settings, per family; every other argument keeps the algorithm's default.
# (Activations by name, so this table can be read without importing torch.)
SETTINGS = {
    ON_POLICY: dict(hidden_sizes=(64, 32), activation="Tanh", steps_per_epoch=4000),
    OFF_POLICY: dict(hidden_sizes=(400, 300), activation="ReLU", steps_per_epoch=10000, batch_size=100,
                     num_test_episodes=10),
    # The Zoo's network for these tasks; the rest of the settings are per task (zoo_dqn_settings).
    DISCRETE: dict(hidden_sizes=(256, 256), activation="ReLU", num_test_episodes=10),
}

# The RL Zoo's tuned DQN settings, in its own names, as rl-baselines3-zoo's hyperparams/dqn.yml gives them at
# commit ce95481b041fe5314c1b2f1a53940d169b9253fc, the version its benchmark.md table (CartPole-v1 at 50k
# steps, Acrobot-v1 and LunarLander-v2 at 100k, MountainCar-v0 at 120k) was made with; later versions of the
# file changed some of them. Every task also has policy_kwargs "dict(net_arch=[256, 256])" (SETTINGS above)
# and SB3's defaults for what the file does not set: tau 1.0 (a hard target copy), exploration_initial_eps 1.0,
# max_grad_norm 10, the Huber loss, Adam. The Zoo ran LunarLander-v2; Gymnasium 1.0 removed it, and v3 is the
# same task with the fixes its docstring lists (bench/README.md, "Discrete control").
ZOO_DQN = {   # n_timesteps, learning_rate, batch_size, buffer_size, learning_starts, gamma,
    #           target_update_interval, train_freq, gradient_steps, exploration_fraction, exploration_final_eps
    "CartPole-v1":    (50_000, 2.3e-3, 64, 100_000, 1000, 0.99, 10, 256, 128, 0.16, 0.04),
    "Acrobot-v1":     (100_000, 6.3e-4, 128, 50_000, 0, 0.99, 250, 4, -1, 0.12, 0.1),
    "LunarLander-v3": (100_000, 6.3e-4, 128, 50_000, 0, 0.99, 250, 4, -1, 0.12, 0.1),
    "MountainCar-v0": (120_000, 4e-3, 128, 10_000, 1000, 0.98, 600, 16, 8, 0.2, 0.07),
}
ZOO_EPOCHS = 10   # progress rows (and greedy evaluations) per run
# What the Zoo's benchmark.md publishes for these DQN settings: mean and standard deviation of the return of
# ONE trained agent (one seed) over about 150,000 steps of greedy evaluation (200 to 1932 episodes), LunarLander
# on v2. The goal of issue 28: our mean over seeds at least this mean on every task.
ZOO_DQN_PUBLISHED = {"CartPole-v1": (500.0, 0.0), "Acrobot-v1": (-76.639, 11.752),
                     "LunarLander-v3": (154.382, 79.241), "MountainCar-v0": (-100.849, 9.925)}


def zoo_dqn_settings(env_id):
    """The Zoo's DQN settings for ``env_id`` in :func:`spinup_lite.dqn`'s arguments, with the run's length.

    The mapping, one to one: learning_rate -> lr, buffer_size -> replay_size, train_freq -> train_every (both in
    environment steps), target_update_interval -> target_update_every (environment steps: SB3 counts the
    target copies in steps taken, not in gradient steps), gradient_steps -> gradient_steps (SB3's -1, "as many
    as steps were taken", is train_freq), exploration_fraction * n_timesteps -> eps_decay_steps (SB3's
    schedule falls linearly from 1.0 over that fraction of the run), exploration_final_eps -> eps_end; batch_size,
    learning_starts and gamma keep their names. Nothing of the file is left unmapped.

    Returns:
        (int, dict): environment steps of a run, and the arguments (``steps_per_epoch`` included).
    """
    from spinup_lite.utils.errors import UserError

    if env_id not in ZOO_DQN:
        raise UserError("the RL Zoo's DQN table has no settings for %s; the zoo budget runs %s"
                        % (env_id, ", ".join(ZOO_DQN)))
    (steps, lr, batch_size, replay_size, learning_starts, gamma, target_update_interval, train_freq,
     gradient_steps, exploration_fraction, eps_end) = ZOO_DQN[env_id]
    return steps, dict(steps_per_epoch=steps // ZOO_EPOCHS, lr=lr, batch_size=batch_size, replay_size=replay_size,
                       learning_starts=learning_starts, gamma=gamma, target_update_every=target_update_interval,
                       train_every=train_freq, gradient_steps=train_freq if gradient_steps == -1 else gradient_steps,
                       eps_decay_steps=round(exploration_fraction * steps), eps_end=eps_end)


class Budget:
    """How long and how often: environment steps per run and seeds, per family, and the default tasks.

    Args:
        steps (dict): family -> environment steps per run (a whole number of epochs).
        seeds (dict): family -> tuple of seeds.
        envs (tuple): the tasks run when ``--envs`` is not given.
        overrides (dict): family -> arguments that replace the benchmark's settings (the smoke budget's
            short epochs).
        committed (bool): whether the results belong in the repository (see :meth:`data_dir`).
        help (str): one line for ``--help``.
        algo_seeds (dict): algorithm name -> tuple of seeds, for an algorithm that runs other seeds than its
            family (SB3's DQN: 3 seeds beside our 5).
        per_task (dict): family -> function ``env_id -> (steps, settings)`` for a family whose length and
            settings depend on the task (the Zoo's DQN settings); its ``steps`` entry is then None.
    """

    def __init__(self, steps, seeds, help, envs=ENVS, overrides=None, committed=False, algo_seeds=None,
                 per_task=None):
        self.steps, self.seeds, self.envs, self.help = steps, seeds, envs, help
        self.overrides = overrides or {}
        self.committed = committed
        self.algo_seeds = algo_seeds or {}
        self.per_task = per_task or {}

    def seeds_of(self, family, algo):
        """The seeds of the runs of algorithm ``algo`` (its name on the command line), of ``family``."""
        return self.algo_seeds.get(algo, self.seeds[family])

    def data_dir(self, name):
        """Where the runs of the budget called ``name`` go by default: the course budget's results are part of
        the book (``book/data/bench/course``, where git keeps only progress.txt and config.json of each run,
        so a fresh clone skips the finished runs); the others go to ``data/bench/NAME``."""
        return osp.join(REPO, "book", "data", "bench", name) if self.committed else osp.join(REPO, "data", "bench", name)

    def settings(self, family, env_id=None):
        """The arguments of every run of ``family`` (on task ``env_id``) at this budget, ``epochs`` included."""
        steps, task_settings = self.steps[family], {}
        if family in self.per_task:
            task_steps, task_settings = self.per_task[family](env_id)
            steps = task_steps if steps is None else steps
        settings = dict(SETTINGS[family], **task_settings)
        settings.update(self.overrides.get(family, {}))
        settings["epochs"] = steps // settings["steps_per_epoch"]
        return settings


THREE_SEEDS, TEN_SEEDS = (0, 10, 20), tuple(range(0, 100, 10))
BUDGETS = {
    "course": Budget(steps={ON_POLICY: 500_000, OFF_POLICY: 100_000},
                     seeds={ON_POLICY: THREE_SEEDS, OFF_POLICY: THREE_SEEDS},
                     help="500k steps on-policy, 100k off-policy, 3 seeds each (its cost: bench/README.md)",
                     committed=True),
    "full": Budget(steps={ON_POLICY: 3_000_000, OFF_POLICY: 3_000_000},
                   seeds={ON_POLICY: THREE_SEEDS, OFF_POLICY: TEN_SEEDS},
                   help="Spinning Up's: 3M steps, 3 seeds on-policy and 10 off-policy (weeks on 2 cores)"),
    "smoke": Budget(steps={ON_POLICY: 400, OFF_POLICY: 400}, seeds={ON_POLICY: (0,), OFF_POLICY: (0,)},
                    envs=("Hopper-v5",),
                    overrides={ON_POLICY: dict(steps_per_epoch=200),
                               OFF_POLICY: dict(steps_per_epoch=200, start_steps=100, update_after=100,
                                                num_test_episodes=2)},
                    help="2 epochs of 200 steps, one seed, Hopper-v5: checks that everything runs"),
    "zoo": Budget(steps={DISCRETE: None}, seeds={DISCRETE: (0, 10, 20, 30, 40)}, envs=DISCRETE_ENVS,
                  algo_seeds={"sb3_dqn": THREE_SEEDS}, per_task={DISCRETE: zoo_dqn_settings}, committed=True,
                  help="DQN at the RL Zoo's budgets and tuned settings, 5 seeds (SB3's: 3)"),
    "zoo-smoke": Budget(steps={DISCRETE: 400}, seeds={DISCRETE: (0,)}, envs=("CartPole-v1",),
                        per_task={DISCRETE: zoo_dqn_settings},
                        overrides={DISCRETE: dict(steps_per_epoch=200, learning_starts=100, num_test_episodes=2)},
                        help="DQN, 2 epochs of 200 steps, one seed, CartPole-v1: checks that everything runs"),
}


def spinup_algorithms():
    """name -> (family, training function) for spinup_lite's algorithms (the six, and DQN)."""
    import spinup_lite

    return {name: (family, getattr(spinup_lite, name))
            for family, names in dict(FAMILIES, **DISCRETE_FAMILIES).items() for name in names}


def build_grids(budget, algorithms, envs, seeds=None, epochs=None):
    """One ExperimentGrid per task and family that has a chosen algorithm (and per set of seeds, where an
    algorithm of the family runs other seeds), task by task, for ``run_grids``. Families the budget has no
    steps for are left out (DQN in the course budget, the MuJoCo families in the zoo budget).

    The runs go in that order, so a suite stopped part-way has finished whole tasks (every algorithm, every
    seed) rather than one algorithm on every task: the benchmarks page can only put a task in its aggregate
    once all six algorithms have finished it.

    Args:
        budget (Budget): the budget.
        algorithms (dict): name -> (family, training function), the algorithms to run.
        envs (sequence of str): Gymnasium ids.
        seeds (sequence of int): None for the budget's seeds of each family.
        epochs (int): None for the budget's; else every run trains this many epochs.

    Returns:
        list of ``(ExperimentGrid, 'algorithm')``. Runs are named ``ALGO_ENV`` (``ppo_hopper-v5``), whatever
        the filters, so a run keeps its folder when the command is given other filters.
    """
    import torch

    from spinup_lite.utils.run_utils import ExperimentGrid

    # Grids of the algorithms of one family that run the same seeds (SB3's DQN runs fewer than ours), for the
    # families that this budget has.
    grids_of_family = {}
    for name, (family, function) in algorithms.items():
        if family in budget.steps:
            chosen_seeds = tuple(seeds if seeds is not None else budget.seeds_of(family, name))
            grids_of_family.setdefault((family, chosen_seeds), []).append(function)
    grids = []
    for env_id in envs:
        for (family, chosen_seeds), functions in grids_of_family.items():
            settings = budget.settings(family, env_id)
            if epochs is not None:
                settings["epochs"] = epochs
            grid = ExperimentGrid(name="")
            grid.add("algorithm", functions, shorthand="", in_name=True)
            grid.add("env_name", env_id, shorthand="", in_name=True)
            grid.add("seed", list(chosen_seeds))
            grid.add("ac_kwargs:hidden_sizes", settings.pop("hidden_sizes"))
            grid.add("ac_kwargs:activation", getattr(torch.nn, settings.pop("activation")))
            for key, value in settings.items():
                grid.add(key, value)
            grids.append((grid, "algorithm"))
    return grids


def make_parser(algorithm_names, default_envs_text, prog, description):
    parser = argparse.ArgumentParser(prog=prog, description=description,
                                     formatter_class=argparse.RawDescriptionHelpFormatter,
                                     epilog="budgets:\n" + "\n".join("  %-7s %s" % (name, budget.help)
                                                                    for name, budget in BUDGETS.items()))
    parser.add_argument("--budget", required=True, choices=sorted(BUDGETS),
                        help="how many steps and seeds (see below)")
    parser.add_argument("--algos", nargs="+", choices=algorithm_names, default=None, metavar="ALGO",
                        help="only these algorithms (default: all of %s)" % ", ".join(algorithm_names))
    parser.add_argument("--envs", nargs="+", default=None, metavar="ENV_ID",
                        help="only these tasks (default: %s); any Gymnasium id works" % default_envs_text)
    parser.add_argument("--seeds", nargs="+", type=int, default=None, metavar="SEED",
                        help="only these seeds (default: the budget's)")
    parser.add_argument("--epochs", type=int, default=None,
                        help="train every run this many epochs instead of the budget's (a larger number "
                             "continues finished runs)")
    parser.add_argument("--workers", type=int, default=1,
                        help="runs at once on this machine, each with one torch thread (default 1)")
    parser.add_argument("--cpu", type=int, default=1,
                        help="processes per run (on-policy algorithms only; default 1)")
    parser.add_argument("--backend", choices=("local", "ray"), default="local",
                        help="local: this machine; ray: one Ray task per run (pip install ray)")
    parser.add_argument("--ray-address", default=None,
                        help="the Ray cluster to join, e.g. auto or HEAD:6379 (default: start Ray here)")
    parser.add_argument("--data_dir", default=None,
                        help="where the runs go (default: book/data/bench/course for the course budget, "
                             "data/bench/BUDGET for the others)")
    parser.add_argument("--status", action="store_true",
                        help="print where every run stands (done, running, left, time left) and exit")
    parser.add_argument("--finished-files", action="store_true",
                        help="print the progress.txt and config.json of every finished run under the data "
                             "folder, one path a line, and exit (to commit them: git add $(... --finished-files))")
    return parser


def main(argv=None, algorithms=None, default_envs=None, prog="python bench/returns_suite.py",
         description=None):
    """The command; ``bench/sb3_returns.py`` calls it with its own algorithms and tasks. Returns the exit code."""
    from spinup_lite.run import check_env_id
    from spinup_lite.utils.errors import UserError
    from spinup_lite.utils.run_utils import ExperimentFailed, run_grids

    # One torch thread per training process, also when the runs go one by one: these networks are small, and
    # threads fighting over the cores of a busy machine slowed an epoch down many times over here.
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    algorithms = algorithms if algorithms is not None else spinup_algorithms()
    default_text = "those of the budget's tasks among %s" % ", ".join(default_envs) if default_envs else \
        "the budget's"
    args = make_parser(sorted(algorithms), default_text, prog, description or __doc__.split("\n\n")[0]
                       ).parse_args(argv)
    budget = BUDGETS[args.budget]
    chosen = {name: algorithms[name] for name in (args.algos or algorithms)}
    # The budget's tasks, or those of them that the caller runs (SB3: Hopper-v5 and HalfCheetah-v5).
    envs = args.envs or [env_id for env_id in budget.envs if default_envs is None or env_id in default_envs]
    data_dir = args.data_dir or budget.data_dir(args.budget)
    if args.finished_files:
        from spinup_lite.utils.benchmark import load_runs

        for run in load_runs(data_dir) if osp.isdir(data_dir) else []:
            for name in ("progress.txt", "config.json"):
                print(osp.relpath(osp.join(run.folder, name)))
        return 0
    try:
        for env_id in envs:
            check_env_id(env_id)
        if args.epochs is not None and args.epochs < 1:
            raise UserError("--epochs needs a whole number of epochs, 1 or more, got %d" % args.epochs)
        grids = build_grids(budget, chosen, envs, args.seeds, args.epochs)
        run_grids(grids, num_cpu=args.cpu, data_dir=data_dir, num_workers=args.workers, backend=args.backend,
                  ray_address=args.ray_address, incremental=True, status_only=args.status)
    except UserError as err:
        print("%s: error: %s" % (osp.basename(prog.split()[-1]), " ".join(str(err).split())), file=sys.stderr)
        return 2
    except ExperimentFailed as failure:
        return failure.code   # its message was printed when it happened
    except KeyboardInterrupt:
        print("interrupted: run the same command again to continue", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
