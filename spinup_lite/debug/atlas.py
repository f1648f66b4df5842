"""What the debugging atlas (``book/*/debugging.md``) computes from run folders: envelopes and signatures.

* :func:`envelope`: the band that healthy runs stay in, epoch by epoch: the median over seeds and the
  lowest and highest seed.
* :func:`q_to_return_ratio`: how the critic's average Q-value compares with the rewards the policy really
  collects, ``Q * (1 - gamma) / (EpRet / EpLen)``. A stationary policy that earns ``r`` per step forever
  has ``Q = r / (1 - gamma)``, so the ratio is about 1 for a task whose episodes do not end, below 1 where
  episodes end early (less future reward), and far above 1 when the critic overestimates.
* :func:`load_signature`: the runs of one bug (or of the healthy reference) made by
  ``bench/debugging_runs.py``, as columns of their progress files.
"""
import json
import os

import numpy as np

from spinup_lite.utils.benchmark import read_progress_columns


def envelope(series):
    """Median, minimum and maximum over runs, epoch by epoch.

    Args:
        series (list of 1-D arrays): one array per run (seed); they are cut to the shortest.

    Returns:
        ``(median, low, high)``: three arrays ``[E]``, ``E`` the length of the shortest series.
    """
    if not series:
        raise ValueError("envelope of no runs")
    epochs = min(len(s) for s in series)
    stacked = np.stack([np.asarray(s, dtype=float)[:epochs] for s in series])
    return np.median(stacked, axis=0), stacked.min(axis=0), stacked.max(axis=0)


def q_to_return_ratio(columns, gamma=0.99):
    """``AverageQ * (1 - gamma) / (AverageEpRet / EpLen)`` per epoch (``AverageQVals`` or ``AverageQ1Vals``)."""
    q = columns["AverageQVals"] if "AverageQVals" in columns else columns["AverageQ1Vals"]
    reward_per_step = columns["AverageEpRet"] / columns["EpLen"]
    return q * (1 - gamma) / reward_per_step


def load_signature(data_dir, name):
    """The runs ``data_dir/name/name_sSEED``: a list of ``(seed, bug, columns)`` sorted by seed.

    ``bug`` is the switch the run trained with (None for a healthy run), read from the run's ``bug.json``;
    ``columns`` maps each column of ``progress.txt`` to an array over epochs. A run still training (fewer
    rows than the ``epochs`` of its ``config.json``) is left out.
    """
    folder = os.path.join(data_dir, name)
    runs = []
    for run in sorted(os.listdir(folder)):
        prefix, run_dir = name + "_s", os.path.join(folder, run)
        if not run.startswith(prefix) or not os.path.isfile(os.path.join(run_dir, "progress.txt")):
            continue
        with open(os.path.join(run_dir, "bug.json")) as f:
            bug = json.load(f)["bug"]
        with open(os.path.join(run_dir, "config.json")) as f:
            epochs = int(json.load(f)["epochs"])
        columns = read_progress_columns(os.path.join(run_dir, "progress.txt"))
        if len(columns.get("Epoch", ())) >= epochs:   # an empty file has no header yet
            runs.append((int(run[len(prefix):]), bug, columns))
    return sorted(runs, key=lambda run: run[0])
