"""Reading and summarising a returns benchmark: the run folders that ``bench/returns_suite.py`` writes.

The folders are ``DATA_DIR/ALGO_ENV/ALGO_ENV_sSEED/`` (``ppo_hopper-v5/ppo_hopper-v5_s10``), each with the
run's ``progress.txt`` and ``config.json``. The benchmark page of the book uses these functions, and so can
you on your own runs:

    runs = load_runs("book/data/bench/course", complete_only=True)
    table = final_returns(runs)                         # {(algo, env): (mean, std, n)}
    off = by_family(runs)[OFF_POLICY]                   # the families are aggregated apart
    scores = normalized_scores(off, random_returns, reference_returns)   # {algo: {env: [score per seed]}}
    iqm, low, high = iqm_with_interval(scores["sac"])
    diff, low, high = mean_difference_interval(sac_returns, sb3_sac_returns)

What is measured (the benchmark's metric, as in Spinning Up's): for the on-policy algorithms the average
return of the training episodes of each epoch (``AverageEpRet``), for the off-policy ones the average return
of the deterministic test episodes that end each epoch (``AverageTestEpRet``).
"""
from __future__ import annotations

import json
import os
import os.path as osp
import re
from dataclasses import dataclass

import numpy as np

from spinup_lite.utils.errors import UserError
from spinup_lite.utils.grid_runs import _whole_rows

ON_POLICY_METRIC, OFF_POLICY_METRIC = "AverageEpRet", "AverageTestEpRet"
RUN_FOLDER = re.compile(r"^(?P<name>(?P<algo>[a-z0-9-]+)_(?P<env>[a-z0-9-]+))_s(?P<seed>\d+)$")


@dataclass
class BenchRun:
    """One run of the benchmark.

    Attributes:
        algo (str): ``'ppo'``, ``'sac'``, ``'sb3-ppo'`` ...
        env (str): the task's folder spelling, lower case (``'hopper-v5'``).
        seed (int): the run's seed.
        steps (np.ndarray [E]): environment steps at the end of each logged epoch (``TotalEnvInteracts``).
        returns (np.ndarray [E]): the benchmark's metric at each epoch (see the module docstring).
        metric (str): the column ``returns`` comes from.
        seconds (float): training time of the whole run (the last ``Time``), in seconds.
        epochs (int): the epochs the run was launched for (``config.json``), ``len(steps)`` when finished.
        folder (str): the run folder.
    """
    algo: str
    env: str
    seed: int
    steps: np.ndarray
    returns: np.ndarray
    metric: str
    seconds: float
    epochs: int
    folder: str

    @property
    def complete(self) -> bool:
        return len(self.steps) >= self.epochs


def read_progress_columns(path):
    """``{column: np.ndarray of floats}`` from a tab-separated progress file, whole rows only (the rows that
    :func:`spinup_lite.utils.grid_runs.run_state` counts as epochs)."""
    header, rows = _whole_rows(path)
    return {name: np.array([float(row[i]) for row in rows]) for i, name in enumerate(header)}


def load_run(folder):
    """The :class:`BenchRun` saved in ``folder``, or None when it is not a benchmark run (or has no rows)."""
    match = RUN_FOLDER.match(osp.basename(osp.normpath(folder)))
    progress, config_path = osp.join(folder, "progress.txt"), osp.join(folder, "config.json")
    if match is None or not osp.isfile(progress):
        return None
    columns = read_progress_columns(progress)
    metric = OFF_POLICY_METRIC if OFF_POLICY_METRIC in columns else ON_POLICY_METRIC
    if metric not in columns or not len(columns[metric]):
        return None
    epochs = len(columns[metric])
    if osp.isfile(config_path):
        with open(config_path) as f:
            epochs = int(json.load(f).get("epochs", epochs))
    return BenchRun(algo=match["algo"], env=match["env"], seed=int(match["seed"]),
                    steps=columns["TotalEnvInteracts"], returns=columns[metric], metric=metric,
                    seconds=float(columns["Time"][-1]) if "Time" in columns else float("nan"),
                    epochs=epochs, folder=folder)


def load_runs(data_dir, complete_only=True):
    """Every run under ``data_dir`` (two levels: ``ALGO_ENV/ALGO_ENV_sSEED``), sorted by algorithm, task, seed.

    Args:
        data_dir (str): the benchmark's data folder.
        complete_only (bool): leave out the runs that have not trained all their epochs yet.
    """
    if not osp.isdir(data_dir):
        raise UserError("%s is not a folder of benchmark runs (bench/returns_suite.py writes them)" % data_dir)
    runs = []
    for group in sorted(os.listdir(data_dir)):
        group_dir = osp.join(data_dir, group)
        if not osp.isdir(group_dir):
            continue
        for name in sorted(os.listdir(group_dir)):
            run = load_run(osp.join(group_dir, name))
            if run is not None and (run.complete or not complete_only):
                runs.append(run)
    return sorted(runs, key=lambda run: (run.algo, run.env, run.seed))


def final_return(run, fraction=0.1):
    """The run's final performance: the mean of its metric over the epochs in the last ``fraction`` of its
    steps (at least the last epoch), the epochs whose ``TotalEnvInteracts`` is above
    ``(1 - fraction)`` times the last one. With the course budget's settings that is always 13 epochs of an
    on-policy run (4000-step epochs: the window (450,000, 500,000] holds epochs 113 to 125) and the last
    evaluation (10 test episodes) of an off-policy run (10,000-step epochs: only the 100,000th step is above
    90,000). :func:`final_window` counts them."""
    last_step = run.steps[-1]
    window = run.steps > last_step * (1 - fraction)
    return float(np.mean(run.returns[window]))


def final_window(run, fraction=0.1):
    """How many epochs :func:`final_return` averages for ``run``."""
    return int(np.count_nonzero(run.steps > run.steps[-1] * (1 - fraction)))


def sample_std(values):
    """The sample standard deviation of ``values`` (``ddof=1``, the unbiased variance's square root), and 0
    for a single value (which has no spread to estimate). With three seeds the population formula
    (``ddof=0``) would be ``sqrt(2/3)``, 18 % smaller."""
    values = np.asarray(values, dtype=float)
    return float(np.std(values, ddof=1)) if len(values) > 1 else 0.0


def final_returns(runs, fraction=0.1):
    """``{(algo, env): (mean, std, n)}`` of :func:`final_return` over seeds; ``std`` is the sample standard
    deviation (:func:`sample_std`, ``ddof=1``; 0 for a single seed)."""
    groups = {}
    for run in runs:
        groups.setdefault((run.algo, run.env), []).append(final_return(run, fraction))
    return {key: (float(np.mean(values)), sample_std(values), len(values)) for key, values in groups.items()}


def curves(runs, algo, env):
    """``(steps [E], returns [S, E])`` of one algorithm on one task, the seeds' curves on a common x axis
    (cut to the shortest run)."""
    chosen = [run for run in runs if run.algo == algo and run.env == env]
    if not chosen:
        raise KeyError((algo, env))
    length = min(len(run.steps) for run in chosen)
    return chosen[0].steps[:length], np.stack([run.returns[:length] for run in chosen])


ON_POLICY, OFF_POLICY = "on-policy", "off-policy"


def family(run):
    """``'on-policy'`` or ``'off-policy'``: which of the two measures ``run`` is judged by (its metric). The two
    families have different budgets and metrics (training episodes of the stochastic policy, against
    deterministic test episodes), so they are aggregated separately."""
    return ON_POLICY if run.metric == ON_POLICY_METRIC else OFF_POLICY


def by_family(runs):
    """``{family: [runs]}`` (see :func:`family`), for aggregating each family on its own."""
    groups = {}
    for run in runs:
        groups.setdefault(family(run), []).append(run)
    return groups


def normalized_scores(runs, random_returns, reference_returns, fraction=0.1):
    """Each run's final return on a scale that the tasks share, fixed from outside the runs: 0 is a uniformly
    random policy's average return on the task (committed, ``book/data/bench/random_returns.json``), 1 a
    published reference score for the task (``book/data/bench/published.json``). Nothing in ``runs`` moves
    the scale, so adding or dropping an algorithm changes no other algorithm's scores, and a bootstrap over
    seeds never pins a task's winner at 1.

    Args:
        runs (list of BenchRun): the runs to score.
        random_returns (dict): env folder spelling (``'hopper-v5'``) -> a random policy's average return.
        reference_returns (dict): env folder spelling -> the published score that counts as 1.

    Returns:
        ``{algo: {env: [score of each seed]}}``.
    """
    scores = {}
    for run in runs:
        if run.env not in random_returns or run.env not in reference_returns:
            raise UserError("no random return or no reference score for %s: add it to the tables passed to "
                            "normalized_scores" % run.env)
        low, high = random_returns[run.env], reference_returns[run.env]
        if high == low:
            raise UserError("the reference score of %s equals its random return (%r): it cannot be the 1 of "
                            "the scale" % (run.env, low))
        score = (final_return(run, fraction) - low) / (high - low)
        scores.setdefault(run.algo, {}).setdefault(run.env, []).append(float(score))
    return scores


def mean_difference_interval(a, b, confidence=0.95, resamples=10000, seed=0):
    """The difference of the means of two independent samples, ``mean(a) - mean(b)``, with a percentile
    bootstrap interval: each resample redraws ``a`` and ``b`` separately, with replacement, at their own sizes.

    With few values per sample the percentile interval is too narrow (with 3 seeds a resample can only take
    10 distinct means), so read it as a lower bound on the uncertainty; with 8 seeds it is a fair guide.

    Returns:
        ``(difference, low, high)``.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if len(a) == 0 or len(b) == 0:
        raise ValueError("the difference of means needs at least one value on each side")
    rng = np.random.default_rng(seed)
    draws = (rng.choice(a, size=(resamples, len(a))).mean(axis=1)
             - rng.choice(b, size=(resamples, len(b))).mean(axis=1))
    alpha = (1 - confidence) / 2
    low, high = np.quantile(draws, [alpha, 1 - alpha])
    return float(a.mean() - b.mean()), float(low), float(high)


def interval_verdict(low, high):
    """What an interval of ``a - b`` decides: ``'a'`` (above 0), ``'b'`` (below 0) or ``None`` (it holds 0)."""
    return "a" if low > 0 else "b" if high < 0 else None


def interquartile_mean(values):
    """The mean of the middle half of ``values`` (the IQM): the lowest and highest quarters are dropped.

    When the count is not a multiple of four, the values at the two edges count in part, so that exactly
    the middle half is averaged (``scipy.stats.trim_mean(x, 0.25)``, which rliable uses, drops whole values
    instead: 3 of 15 at each end). Robust to one failed seed, and less noisy than the median."""
    x = np.sort(np.asarray(values, dtype=float).ravel())
    n = len(x)
    if n == 0:
        raise ValueError("the interquartile mean of no values")
    # Weight of each sorted value: the overlap of [i, i+1) with [n/4, 3n/4), over n/2.
    edges = np.arange(n + 1)
    weights = np.clip(np.minimum(edges[1:], 0.75 * n) - np.maximum(edges[:-1], 0.25 * n), 0, None)
    return float(np.sum(weights * x) / np.sum(weights))


def iqm_with_interval(scores_by_task, confidence=0.95, resamples=2000, seed=0):
    """The IQM of all of an algorithm's scores, with a stratified bootstrap interval.

    Each resample draws, for every task separately, as many runs as that task has, with replacement (the
    tasks stay fixed; the seeds are what is uncertain), and takes the IQM of the pooled draws. The interval is
    the ``(1 - confidence) / 2`` and ``(1 + confidence) / 2`` quantiles of those IQMs (percentile bootstrap).

    Args:
        scores_by_task (dict): env -> list of scores (one per seed), as :func:`normalized_scores` gives.

    Returns:
        ``(iqm, low, high)``.
    """
    rng = np.random.default_rng(seed)
    tasks = [np.asarray(values, dtype=float) for _, values in sorted(scores_by_task.items())]
    point = interquartile_mean(np.concatenate(tasks))
    draws = np.empty(resamples)
    for i in range(resamples):
        draws[i] = interquartile_mean(np.concatenate([rng.choice(values, size=len(values)) for values in tasks]))
    alpha = (1 - confidence) / 2
    low, high = np.quantile(draws, [alpha, 1 - alpha])
    return point, float(low), float(high)


def mean_with_interval(values, confidence=0.95, resamples=2000, seed=0):
    """The mean of ``values`` (one final return per seed) with a percentile-bootstrap interval for it.

    Each resample draws as many values as there are, with replacement, and takes their mean; the interval is
    the ``(1 - confidence) / 2`` and ``(1 + confidence) / 2`` quantiles of those means. With 3 to 5 seeds the
    interval cannot reach beyond the lowest and highest seed, and it is narrower than it should be (the
    bootstrap does not know the spread it has not seen): read it as the seeds' spread, not as a guarantee.

    Returns:
        ``(mean, low, high)``; a single value gives ``(value, value, value)``.
    """
    x = np.asarray(values, dtype=float).ravel()
    if len(x) == 0:
        raise ValueError("the mean of no values")
    rng = np.random.default_rng(seed)
    means = rng.choice(x, size=(resamples, len(x))).mean(axis=1)
    alpha = (1 - confidence) / 2
    low, high = np.quantile(means, [alpha, 1 - alpha])
    return float(x.mean()), float(low), float(high)


def task_id(env):
    """The Gymnasium id of a task from its folder spelling: ``'hopper-v5'`` -> ``'Hopper-v5'``."""
    import gymnasium as gym

    for name in gym.registry:
        if name.lower() == env.lower():
            return name
    raise UserError("no Gymnasium environment is called %r (in any case)" % env)


def random_policy_return(env_id, episodes=10, seed=0):
    """The average return of uniformly random actions on ``env_id`` over ``episodes`` episodes (the zero of
    :func:`normalized_scores`). The book does not simulate it at build time: ``bench/random_returns.py``
    writes these numbers for the suite's tasks into ``book/data/bench/random_returns.json``, which the
    benchmarks page reads."""
    import gymnasium as gym

    env = gym.make(env_id)
    env.action_space.seed(seed)
    total = 0.0
    for episode in range(episodes):
        env.reset(seed=seed + episode)
        done = False
        while not done:
            _, reward, terminated, truncated, _ = env.step(env.action_space.sample())
            total += float(reward)
            done = terminated or truncated
    env.close()
    return total / episodes
