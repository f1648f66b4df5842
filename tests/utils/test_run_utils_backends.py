"""Tests of how ExperimentGrid runs its variants: incrementally, in a local pool of workers, on Ray.

The runs are real subprocesses. Most use a fake training function that records what it saw; the ones that
check resuming train spinup_lite's PPO on CartPole-v1 for a few epochs of 100 steps.
"""
import json
import os
import os.path as osp
import subprocess
import sys
import time

import pytest

from spinup_lite import ppo
from spinup_lite.utils import grid_backends, run_utils
from spinup_lite.utils.errors import UserError
from spinup_lite.utils.run_utils import ExperimentFailed, ExperimentGrid, run_state


def _timing_thunk(seconds=1.5, fail_seed=None):
    """A fake training function: sleeps, and records when it ran, its threads and its parent process."""
    def thunk(env_fn=None, logger_kwargs=None, seed=0, **kwargs):
        start = time.time()
        if seed == fail_seed:
            raise RuntimeError("this fake run breaks")
        import torch

        time.sleep(seconds)
        with open("/proc/%d/cmdline" % os.getppid(), "rb") as f:
            parent = f.read().replace(b"\0", b" ").decode(errors="replace")
        record = dict(start=start, end=time.time(), seed=seed, torch_threads=torch.get_num_threads(),
                      omp=os.environ.get("OMP_NUM_THREADS"), parent=parent)
        with open(osp.join(logger_kwargs["output_dir"], "record.json"), "w") as f:
            json.dump(record, f)
        print("fake run with seed %d done" % seed)
    return thunk


def _read_record(run_dir):
    with open(osp.join(run_dir, "record.json")) as f:
        return json.load(f)


def _ppo_grid(epochs, gamma=0.99):
    grid = ExperimentGrid("inc")
    grid.add("env_name", "CartPole-v1")
    grid.add("seed", [0])
    grid.add("epochs", epochs)
    grid.add("steps_per_epoch", 100)
    grid.add("train_pi_iters", 5)
    grid.add("train_v_iters", 5)
    grid.add("gamma", gamma)
    grid.add("ac_kwargs:hidden_sizes", (16,))
    return grid


def _epochs_in(run_dir):
    with open(osp.join(run_dir, "progress.txt")) as f:
        lines = f.read().splitlines()
    column = lines[0].split("\t").index("Epoch")
    return [int(float(line.split("\t")[column])) for line in lines[1:]]


# ----------------------------------------------------------------------------------------------------------
# run_state
# ----------------------------------------------------------------------------------------------------------

def test_run_state_from_rows_checkpoint_and_lock(tmp_path):
    run_dir = str(tmp_path / "run")
    assert run_state(run_dir, 3) == ("new", 0, None)
    os.makedirs(osp.join(run_dir, "pyt_save"))
    # Two whole rows and one cut short by a crash, which is not an epoch.
    with open(osp.join(run_dir, "progress.txt"), "w") as f:
        f.write("Epoch\tAverageEpRet\tTime\n0\t1.0\t2.0\n1\t2.0\t5.0\n2\t3.")
    assert run_state(run_dir, 3) == ("new", 2, 2.5)   # no checkpoint: it must start again
    open(osp.join(run_dir, "pyt_save", "checkpoint.pt"), "wb").close()
    assert run_state(run_dir, 3) == ("partial", 2, 2.5)
    assert run_state(run_dir, 2)[0] == "done"
    # A folder locked by another live process is running, whatever its rows say.
    holder = _hold_lock(run_dir)
    try:
        assert run_state(run_dir, 2)[0] == "running"
    finally:
        holder.communicate("")
    assert run_state(run_dir, 2)[0] == "done"


# ----------------------------------------------------------------------------------------------------------
# Incremental grids (one by one)
# ----------------------------------------------------------------------------------------------------------

def test_incremental_grid_skips_done_runs_resumes_longer_ones_and_refuses_other_arguments(tmp_path, capsys):
    data_dir = str(tmp_path)
    run_dir = osp.join(data_dir, "inc", "inc_s0")
    assert _ppo_grid(2).run(ppo, data_dir=data_dir, incremental=True) == {"finished": [run_dir]}
    assert _epochs_in(run_dir) == [0, 1]
    with open(osp.join(run_dir, "progress.txt")) as f:
        before = f.read()

    capsys.readouterr()
    assert _ppo_grid(2).run(ppo, data_dir=data_dir, incremental=True) == {"done": [run_dir]}
    out = capsys.readouterr().out
    assert "done     inc_s0" in out and "Nothing to start" in out
    with open(osp.join(run_dir, "progress.txt")) as f:
        assert f.read() == before   # not run again

    with pytest.raises(UserError, match="other values of gamma"):
        _ppo_grid(3, gamma=0.9).run(ppo, data_dir=data_dir, incremental=True)

    # More epochs than it has: it continues from its checkpoint, and its first rows stay as they were.
    assert _ppo_grid(3).run(ppo, data_dir=data_dir, incremental=True) == {"resumed": [run_dir]}
    assert "continues from its checkpoint" in capsys.readouterr().out
    assert _epochs_in(run_dir) == [0, 1, 2]
    with open(osp.join(run_dir, "progress.txt")) as f:
        assert f.read().startswith(before)


def _hold_lock(run_dir):
    """A live process holding the lock of ``run_dir`` until its stdin closes."""
    holder = subprocess.Popen([sys.executable, "-c", "import sys; from spinup_lite.utils.run_lock import RunLock; "
                               "lock = RunLock(sys.argv[1]); print('locked', flush=True); sys.stdin.read()",
                               run_dir], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "locked"
    return holder


def test_incremental_grid_leaves_a_run_that_another_process_holds_alone(tmp_path, capsys):
    grid = ExperimentGrid("held")
    grid.add("seed", [0, 1])
    held, free = (str(tmp_path / "held" / ("held_s%d" % seed)) for seed in (0, 1))
    holder = _hold_lock(held)
    try:
        outcomes = grid.run(_timing_thunk(seconds=0.1), data_dir=str(tmp_path), incremental=True)
    finally:
        holder.communicate("")
    assert outcomes == {"running": [held], "finished": [free]}
    table = capsys.readouterr().out
    assert "running  held_s0" in table and "by process %d" % holder.pid in table
    assert not osp.exists(osp.join(held, "record.json")) and osp.exists(osp.join(free, "record.json"))


def test_status_only_starts_nothing(tmp_path, capsys):
    grid = ExperimentGrid("st")
    grid.add("seed", [0, 1])
    grid.add("epochs", 4)
    outcomes = grid.run(_timing_thunk(), data_dir=str(tmp_path), incremental=True, status_only=True)
    assert outcomes == {"new": [str(tmp_path / "st" / "st_s0"), str(tmp_path / "st" / "st_s1")]}
    assert "0/4 epochs" in capsys.readouterr().out
    assert not (tmp_path / "st").exists()


@pytest.mark.parametrize("options, message", [
    (dict(backend="slurm"), "backend must be"),
    (dict(num_workers=0), "num_workers"),
    (dict(num_workers=2.5), "num_workers"),
    (dict(backend="ray", num_workers=2), "cluster decides"),
    (dict(ray_address="auto"), "backend='ray'"),
    (dict(status_only=True), "incremental=True"),
    (dict(incremental=True, datestamp=True), "drop datestamp"),
])
def test_options_that_do_not_fit_together(tmp_path, options, message):
    grid = ExperimentGrid("opt")
    grid.add("seed", [0])
    with pytest.raises(UserError, match=message):
        grid.run(_timing_thunk(), data_dir=str(tmp_path), **options)
    assert not (tmp_path / "opt").exists()


# ----------------------------------------------------------------------------------------------------------
# The local pool
# ----------------------------------------------------------------------------------------------------------

def test_local_pool_runs_two_at_once_with_one_torch_thread_each(tmp_path, capfd):
    grid = ExperimentGrid("pool")
    grid.add("seed", [0, 1])
    threads_here = os.environ.get("OMP_NUM_THREADS")
    outcomes = grid.run(_timing_thunk(seconds=2.0), data_dir=str(tmp_path), num_workers=2)
    assert os.environ.get("OMP_NUM_THREADS") == threads_here   # only the workers' runs are changed
    run_dirs = [str(tmp_path / "pool" / ("pool_s%d" % seed)) for seed in (0, 1)]
    assert sorted(outcomes["finished"]) == run_dirs
    first, second = (_read_record(run_dir) for run_dir in run_dirs)
    # Both sleeps overlapped: they ran at the same time, not one after the other.
    assert first["start"] < second["end"] and second["start"] < first["end"]
    for record in (first, second):
        assert record["torch_threads"] == 1 and record["omp"] == "1"
    # What a run printed is in its folder, not on the console, which gets one line per run.
    for seed, run_dir in zip((0, 1), run_dirs):
        with open(osp.join(run_dir, run_utils.RUN_LOG_FILE)) as f:
            assert "fake run with seed %d done" % seed in f.read()
    out = capfd.readouterr().out
    assert "fake run with seed" not in out
    assert out.count("finished in") == 2


def test_local_pool_finishes_the_other_runs_when_one_fails(tmp_path, capfd):
    grid = ExperimentGrid("poolfail")
    grid.add("seed", [0, 1])
    with pytest.raises(ExperimentFailed) as caught:
        grid.run(_timing_thunk(seconds=0.1, fail_seed=0), data_dir=str(tmp_path), num_workers=2)
    assert caught.value.output_dir == str(tmp_path / "poolfail" / "poolfail_s0")
    assert _read_record(str(tmp_path / "poolfail" / "poolfail_s1"))["seed"] == 1
    with open(str(tmp_path / "poolfail" / "poolfail_s0" / run_utils.RUN_LOG_FILE)) as f:
        assert "RuntimeError: this fake run breaks" in f.read()
    assert "1 run(s) failed" in capfd.readouterr().err


# ----------------------------------------------------------------------------------------------------------
# Ray
# ----------------------------------------------------------------------------------------------------------

def test_ray_backend_without_ray_is_a_one_line_error(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)   # makes `import ray` fail
    grid = ExperimentGrid("noray")
    grid.add("seed", [0])
    with pytest.raises(UserError, match=r"pip install \"spinup_lite\[ray\]\""):
        grid.run(_timing_thunk(), data_dir=str(tmp_path), backend="ray")
    assert not (tmp_path / "noray").exists()


class _FakeRay:
    """Stands in for the ray module: records ``init`` calls."""

    def __init__(self, initialized):
        self.initialized, self.init_calls = initialized, []

    def is_initialized(self):
        return self.initialized

    def init(self, **kwargs):
        self.init_calls.append(kwargs)
        self.initialized = True


@pytest.mark.parametrize("initialized, address, init_calls, started_here", [
    (False, None, [dict(include_dashboard=False)], True),   # no instance yet: one on this machine, stopped after
    (False, "HOST:6379", [dict(address="HOST:6379")], True),  # join the cluster (tests/bench/test_ray_cluster.py)
    (True, None, [], False),                                  # the caller's instance: used, and left running
])
def test_the_grid_starts_or_joins_ray_only_when_no_instance_is_up(monkeypatch, initialized, address, init_calls,
                                                                   started_here):
    """Without Ray's start-up cost; the real Ray runs below use an instance the test started (the grid must then
    leave it up), and test_ray_cluster.py a cluster the grid joins and leaves."""
    fake = _FakeRay(initialized)
    monkeypatch.setitem(sys.modules, "ray", fake)
    assert grid_backends._connect_ray(address) == (fake, started_here)
    assert fake.init_calls == init_calls


def test_ray_backend_on_a_local_instance(tmp_path, capfd):
    """Scheduling on a real Ray instance (two CPUs), and DQN trained through it (its runs in Ray's workers)."""
    ray = pytest.importorskip("ray", reason="ray is an optional extra (pip install \"spinup_lite[ray]\"); "
                                            "without it the Ray backend cannot be tested")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        grid = ExperimentGrid("ray")
        grid.add("seed", [0, 1])
        outcomes = grid.run(_timing_thunk(seconds=2.0), data_dir=str(tmp_path), backend="ray")
        assert ray.is_initialized()   # a Ray instance the caller started stays up
        # Two processes per run ask for two CPUs per task: on two CPUs the runs must take turns.
        wide = ExperimentGrid("ray2")
        wide.add("seed", [0, 1])
        wide.run(_timing_thunk(seconds=2.0), num_cpu=2, data_dir=str(tmp_path), backend="ray")
        _check_dqn_grid(tmp_path, "ray", dict(backend="ray"))
    finally:
        ray.shutdown()
    first, second = (_read_record(str(tmp_path / "ray2" / ("ray2_s%d" % seed))) for seed in (0, 1))
    assert first["end"] < second["start"] or second["end"] < first["start"]
    run_dirs = [str(tmp_path / "ray" / ("ray_s%d" % seed)) for seed in (0, 1)]
    assert sorted(outcomes["finished"]) == run_dirs
    first, second = (_read_record(run_dir) for run_dir in run_dirs)
    for record in (first, second):
        assert "ray::" in record["parent"]   # launched by a Ray worker process
        assert record["torch_threads"] == 1
    # Two CPUs and one CPU per task: both ran at once.
    assert first["start"] < second["end"] and second["start"] < first["end"]
    assert capfd.readouterr().out.count("finished in") == 6   # the four timed runs and the two DQN runs


# ----------------------------------------------------------------------------------------------------------
# DQN through both parallel backends
# ----------------------------------------------------------------------------------------------------------

def _check_dqn_grid(tmp_path, backend, options):
    """Train two tiny DQN runs through ``grid.run(..., **options)`` and check what each one wrote."""
    from spinup_lite import dqn

    grid = ExperimentGrid("dqn" + backend)
    grid.add("env_name", "CartPole-v1")
    grid.add("seed", [0, 1])
    grid.add("epochs", 1)
    grid.add("steps_per_epoch", 120)
    grid.add("learning_starts", 40)
    grid.add("num_test_episodes", 1)
    grid.add("ac_kwargs:hidden_sizes", (8,))
    outcomes = grid.run(dqn, data_dir=str(tmp_path), **options)
    run_dirs = [str(tmp_path / ("dqn" + backend) / ("dqn%s_s%d" % (backend, seed))) for seed in (0, 1)]
    assert sorted(outcomes["finished"]) == run_dirs
    for run_dir in run_dirs:
        with open(osp.join(run_dir, "progress.txt")) as f:
            header, row = [line.rstrip("\n").split("\t") for line in f]
        assert row[header.index("TotalEnvInteracts")] == "120" and row[header.index("LossQ")] != "nan"
        assert run_state(run_dir, 1)[0] == "done"


def test_dqn_grid_runs_in_worker_processes(tmp_path):
    _check_dqn_grid(tmp_path, "local", dict(num_workers=2))
