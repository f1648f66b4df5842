"""The returns suite on a real two-node Ray cluster, on this machine, losing its worker node mid-grid.

A head (``ray start --head``) and a second node (``ray start --address HEAD``), each a Ray node of its own with
one CPU and its own resource, run the suite's smoke budget on CartPole-v1 (tiny runs: a few seconds each, so
the test costs well under a minute of CPU). Once a run is under way on the worker node, that node is killed
(SIGKILL to its processes: the raylet, its Ray workers and the run they train). The grid must still complete:
every run exactly once, every epoch logged exactly once, the killed run continued (or restarted) by Ray on the
head. This is the full budget's way of running (bench/README.md, "On several machines: Ray"), scaled down.
"""
import json
import os
import os.path as osp
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

import pytest

ray = pytest.importorskip("ray", reason="ray is an optional extra (pip install \"spinup_lite[ray]\")")
psutil = pytest.importorskip("psutil", reason="psutil comes with ray")

REPO = osp.dirname(osp.dirname(osp.dirname(osp.abspath(__file__))))
SUITE = osp.join(REPO, "bench", "returns_suite.py")
RAY = osp.join(osp.dirname(sys.executable), "ray")
ALGOS, SEEDS, EPOCHS = ("vpg",), (0, 1, 2), 3


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start_node(arguments, log_path, env):
    """``ray start ... --block`` in a session of its own, so that the node's processes (raylet, Ray workers,
    what they start) are one process group that the test can kill, and nothing else."""
    log = open(log_path, "w")
    return subprocess.Popen([RAY, "start", "--block", "--disable-usage-stats"] + arguments, stdout=log,
                            stderr=subprocess.STDOUT, env=env, start_new_session=True)


def _wait_for(predicate, seconds, what):
    deadline = time.time() + seconds
    while time.time() < deadline:
        if predicate():
            return
        time.sleep(0.5)
    raise AssertionError("timed out waiting for " + what)


def _blocking(log_path):
    with open(log_path) as f:
        return "will now block" in f.read()


def _kill_group(process):
    """SIGTERM to the node's process group, up to 2 s for ``ray start`` to stop its node, then SIGKILL to
    whatever of the group is left."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(process.pid, sig)
        except ProcessLookupError:
            return
        if sig == signal.SIGTERM:
            try:
                process.wait(timeout=2)
            except subprocess.TimeoutExpired:
                pass
    process.wait()


@pytest.fixture
def two_node_cluster(tmp_path):
    """``(address, worker node process)`` of a head and one worker node, each with 1 CPU; stopped after the test
    by killing their own process groups (never ``ray stop``, which would stop every Ray on the machine)."""
    # Ray's socket paths must stay short: its temporary folder goes under /tmp, not pytest's deep tmp_path.
    temp_dir = tempfile.mkdtemp(prefix="rt", dir="/tmp")
    port = _free_port()
    env = dict(os.environ, RAY_USAGE_STATS_ENABLED="0", OMP_NUM_THREADS="1")
    head_log, worker_log = str(tmp_path / "head.log"), str(tmp_path / "worker.log")
    head = _start_node(["--head", "--port=%d" % port, "--num-cpus=1", "--resources=%s" % json.dumps({"head": 1}),
                        "--include-dashboard=false", "--temp-dir=%s" % temp_dir], head_log, env)
    worker = None
    try:
        _wait_for(lambda: _blocking(head_log), 120, "the head node")
        address = "127.0.0.1:%d" % port
        worker = _start_node(["--address=%s" % address, "--num-cpus=1",
                              "--resources=%s" % json.dumps({"worker": 1})], worker_log, env)
        _wait_for(lambda: _blocking(worker_log), 120, "the worker node")
        yield address, worker
    finally:
        for process in (worker, head):
            if process is not None:
                _kill_group(process)
        shutil.rmtree(temp_dir, ignore_errors=True)


def _runs_on(node):
    """The run folders that training processes under ``node`` (a ``ray start`` process) have open."""
    folders = set()
    for child in psutil.Process(node.pid).children(recursive=True):
        try:
            if "run_entrypoint" not in " ".join(child.cmdline()):
                continue
            for opened in child.open_files():
                if opened.path.endswith("progress.txt"):
                    folders.add(osp.dirname(opened.path))
        except psutil.Error:
            continue
    return folders


def _rows(run_dir):
    with open(osp.join(run_dir, "progress.txt")) as f:
        lines = f.read().splitlines()
    if not lines:   # just created: the header is not written yet
        return []
    header = lines[0].split("\t")
    return [dict(zip(header, line.split("\t"))) for line in lines[1:]]


def _kill_worker_once_a_run_there_has_logged_an_epoch(worker, driver, driver_log, seconds=240):
    """SIGKILL the worker node's process group as soon as one of its runs has logged its first epoch (the grid is
    then under way on both nodes); returns the run folders that node had open.

    Finding the node's runs walks its process tree (slow on a loaded machine); a run's epochs take a fraction of a
    second. So the slow scan only finds a run, and its progress file is then read every 50 ms until its first row
    is there: the kill cannot miss the window between the first row and the run's end. Fails at once, with the
    driver's output, if the grid ends before any run reached the worker node."""
    deadline = time.time() + seconds
    while time.time() < deadline:
        if driver.poll() is not None:
            with open(driver_log) as f:
                raise AssertionError("the grid ended before a run on the worker node had logged an epoch:\n"
                                     + f.read()[-3000:])
        for folder in _runs_on(worker):
            watch_until = time.time() + 30
            while time.time() < watch_until:
                rows = len(_rows(folder))
                if rows >= EPOCHS:   # finished in between (only on a very slow scan): look for the next run
                    break
                if rows >= 1:
                    under_way = _runs_on(worker) | {folder}
                    os.killpg(worker.pid, signal.SIGKILL)
                    return under_way
                time.sleep(0.05)
        time.sleep(0.2)
    raise AssertionError("timed out after %d s waiting for a run under way on the worker node" % seconds)


def test_the_suite_completes_on_two_ray_nodes_when_the_worker_node_dies(tmp_path, two_node_cluster):
    address, worker = two_node_cluster
    data_dir = str(tmp_path / "bench")
    command = [sys.executable, SUITE, "--budget", "smoke", "--backend", "ray", "--ray-address", address,
               "--envs", "CartPole-v1", "--algos", *ALGOS, "--seeds", *map(str, SEEDS), "--epochs", str(EPOCHS),
               "--data_dir", data_dir]
    started = time.time()
    # The driver's output goes to a file, not a pipe: nobody reads a pipe while the test watches the worker node,
    # and a full one would stall the driver.
    driver_log = str(tmp_path / "driver.log")
    with open(driver_log, "w") as log:
        driver = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT,
                                  env=dict(os.environ, SPINUP_LITE_WAIT="0", RAY_USAGE_STATS_ENABLED="0"))
    try:
        killed = _kill_worker_once_a_run_there_has_logged_an_epoch(worker, driver, driver_log)
        driver.wait(timeout=300)
    finally:
        if driver.poll() is None:
            driver.kill()
    with open(driver_log) as f:
        output = f.read()
    assert driver.returncode == 0, output[-3000:]
    assert killed, "no run was found on the worker node when it was killed"
    names = ["%s_cartpole-v1" % algo for algo in ALGOS]
    run_dirs = [osp.join(data_dir, name, "%s_s%d" % (name, seed)) for name in names for seed in SEEDS]
    assert sorted(osp.join(data_dir, name, run) for name in names for run in os.listdir(osp.join(data_dir, name))) \
        == sorted(run_dirs)                                           # no run lost, none made twice
    for run_dir in run_dirs:
        rows = _rows(run_dir)
        assert [int(row["Epoch"]) for row in rows] == list(range(EPOCHS)), run_dir   # each epoch once
        assert [int(row["TotalEnvInteracts"]) for row in rows] == [200 * (i + 1) for i in range(EPOCHS)]
    for run_dir in killed:   # the runs the dead node was training were taken up again, on the head
        assert run_dir in run_dirs and len(_rows(run_dir)) == EPOCHS
    assert "0 left, 0 failed" in output.splitlines()[-1] or "0 left, 0 failed" in output, output[-2000:]
    print("two-node Ray grid: %d runs, worker node killed during %s, %.0f s in all"
          % (len(run_dirs), ", ".join(osp.basename(d) for d in sorted(killed)), time.time() - started))
