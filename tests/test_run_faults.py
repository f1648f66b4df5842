"""The command line on a bad day, for real: Ctrl-C at several moments, SIGKILL at several points of a grid
continued with ``--incremental``, two such commands at once, and how fast a usage error is answered.

Every test starts ``python -m spinup_lite.run`` as a user would, in its own process group, and makes the fault
with a real signal; it then checks the exit status, that stderr is one line (no traceback from any process),
and that no row or checkpoint was lost or written twice. Runs are tiny (CartPole, a few 300-step epochs).
"""
import os
import os.path as osp
import signal
import subprocess
import sys
import time

import pytest
import torch

from spinup_lite.utils.run_utils import run_state

REPO_ROOT = osp.dirname(osp.dirname(osp.abspath(__file__)))
pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="process groups and signals")

TINY = ["--env", "CartPole-v1", "--steps_per_epoch", "300", "--hid", "[8]", "--train_pi_iters", "2",
        "--train_v_iters", "2"]


def _start(args, tmp_path, name):
    """``python -m spinup_lite.run ARGS`` in a process group of its own (as a shell runs a foreground job);
    its output goes to tmp_path/name.out|err."""
    env = dict(os.environ, SPINUP_LITE_WAIT="0", PYTHONPATH=REPO_ROOT)
    out, err = open(tmp_path / (name + ".out"), "w"), open(tmp_path / (name + ".err"), "w")
    return subprocess.Popen([sys.executable, "-m", "spinup_lite.run"] + args, stdout=out, stderr=err, env=env,
                            cwd=str(tmp_path), start_new_session=True)


def _finish(process, tmp_path, name, timeout=240):
    """Wait for ``process``; returns ``(exit status, stderr text)``."""
    try:
        code = process.wait(timeout=timeout)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    return code, (tmp_path / (name + ".err")).read_text()


def _run(args, tmp_path, name):
    return _finish(_start(args, tmp_path, name), tmp_path, name)


def _wait_for(condition, timeout, what, process=None):
    deadline = time.time() + timeout
    while time.time() < deadline:
        value = condition()
        if value:
            return value
        if process is not None and process.poll() is not None:
            raise AssertionError("the launcher ended (status %s) before %s" % (process.returncode, what))
        time.sleep(0.002)
    raise AssertionError("waited %gs for %s" % (timeout, what))


def _rows(run_dir, without=("Time",)):
    """The rows of progress.txt as lists of cells (without the Time column, which differs between runs)."""
    with open(osp.join(run_dir, "progress.txt")) as f:
        lines = f.read().splitlines()
    header = lines[0].split("\t")
    keep = [j for j, key in enumerate(header) if key not in without]
    return [[row.split("\t")[j] for j in keep] for row in lines[1:]]


def _epochs(run_dir):
    with open(osp.join(run_dir, "progress.txt")) as f:
        lines = f.read().splitlines()
    column = lines[0].split("\t").index("Epoch")
    return [int(float(line.split("\t")[column])) for line in lines[1:]]


def _whole_epochs(run_dir):
    return run_state(run_dir, None)[1]


def _assert_one_interrupted_line(code, err):
    assert code == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("spinup_lite: interrupted: "), err
    return lines[0]


# ----------------------------------------------------------------------------------------------------------
# Ctrl-C
# ----------------------------------------------------------------------------------------------------------

def test_ctrl_c_at_any_moment_ends_with_130_one_line_and_an_exact_resume(tmp_path):
    """SIGINT to the launcher's process group during start-up and in the middle of training: exit 130, one
    line naming the run folder and the --resume command, no traceback; the resumed run then gives the same
    rows as a run that was never interrupted."""
    data = str(tmp_path / "data")
    epochs = ["--epochs", "3"]
    code, err = _run(["ppo"] + TINY + epochs + ["--exp_name", "straight", "--data_dir", data], tmp_path, "straight")
    assert code == 0, err
    expected = _rows(osp.join(data, "straight", "straight_s0"))
    assert len(expected) == 3

    run_dir = osp.join(data, "cut", "cut_s0")
    moments = {
        # while the launcher checks the call and imports torch (nothing written yet, or only launch.json)
        "start-up": lambda: True,
        # right after the checkpoint of epoch 0, while epoch 1 is being collected
        "mid-epoch": lambda: osp.isfile(osp.join(run_dir, "pyt_save", "checkpoint.pt")),
    }
    for moment, ready in moments.items():
        launcher = _start(["ppo"] + TINY + epochs + ["--exp_name", "cut", "--data_dir", data], tmp_path, moment)
        _wait_for(ready, 240, "the moment %s" % moment, launcher)
        if moment == "start-up":
            time.sleep(1.0)   # past the interpreter's own start (see spinup_lite.utils.interrupts)
        os.killpg(launcher.pid, signal.SIGINT)
        line = _assert_one_interrupted_line(*_finish(launcher, tmp_path, moment))
        if osp.isfile(osp.join(run_dir, "launch.json")):
            assert run_dir in line and "python -m spinup_lite.run --resume %s" % run_dir in line, line
        else:
            assert line == "spinup_lite: interrupted: stopped before a run started; nothing was saved", line
        if moment == "mid-epoch":
            assert "whole epoch(s) in progress.txt and the last checkpoint are kept" in line, line
            torch.load(osp.join(run_dir, "pyt_save", "checkpoint.pt"), weights_only=True)  # intact

    code, err = _run(["--resume", run_dir], tmp_path, "resume")
    assert code == 0, err
    assert _rows(run_dir) == expected


def test_ctrl_c_while_a_checkpoint_is_written_keeps_the_last_one(tmp_path):
    """Wide networks make checkpoint.pt large enough (~100 MB) to catch its write (the .tmp file exists):
    SIGINT then gives exit 130 and one line, the previous checkpoint still loads, and --resume completes the
    run with every epoch logged once."""
    data = str(tmp_path / "data")
    run_dir = osp.join(data, "wide", "wide_s0")
    tmp_file = osp.join(run_dir, "pyt_save", "checkpoint.pt.tmp")
    args = ["ppo", "--env", "CartPole-v1", "--steps_per_epoch", "50", "--hid", "[1500,1500]", "--train_pi_iters",
            "1", "--train_v_iters", "1", "--epochs", "4", "--exp_name", "wide", "--data_dir", data]
    launcher = _start(args, tmp_path, "wide")
    _wait_for(lambda: osp.isfile(tmp_file[:-len(".tmp")]) and osp.exists(tmp_file), 240,
              "a checkpoint write after the first epoch", launcher)
    os.killpg(launcher.pid, signal.SIGINT)
    line = _assert_one_interrupted_line(*_finish(launcher, tmp_path, "wide"))
    assert "--resume %s" % run_dir in line
    saved = torch.load(osp.join(run_dir, "pyt_save", "checkpoint.pt"), weights_only=True)
    assert 0 <= saved["epoch"] < 4

    code, err = _run(["--resume", run_dir], tmp_path, "wide-resume")
    assert code == 0, err
    assert _epochs(run_dir) == [0, 1, 2, 3]


# ----------------------------------------------------------------------------------------------------------
# Continuing an interrupted grid: --incremental
# ----------------------------------------------------------------------------------------------------------

def _kill(launcher):
    os.killpg(launcher.pid, signal.SIGKILL)   # the launcher and everything it started, at once
    launcher.wait(timeout=30)


def test_a_grid_killed_anywhere_completes_every_run_exactly_once_with_incremental(tmp_path):
    """A grid of three seeds, stopped by Ctrl-C in its first run, then by SIGKILL before a run's first
    checkpoint, in the middle of the grid and right after a run ended; each time the same command with
    --incremental continues it. In the end every run has each epoch exactly once, and one more
    --incremental starts nothing."""
    data = str(tmp_path / "data")
    grid = ["ppo"] + TINY + ["--epochs", "3", "--seed", "0", "10", "20", "--exp_name", "g", "--data_dir", data]
    runs = [osp.join(data, "g", "g_s%d" % seed) for seed in (0, 10, 20)]

    # Ctrl-C during the first run: the line gives the command that continues the whole grid.
    launcher = _start(grid, tmp_path, "first")
    _wait_for(lambda: _whole_epochs(runs[0]) >= 1, 240, "the first epoch", launcher)
    os.killpg(launcher.pid, signal.SIGINT)
    line = _assert_one_interrupted_line(*_finish(launcher, tmp_path, "first"))
    assert "the grid stopped in the run %s" % runs[0] in line and line.endswith(
        "--data_dir %s --incremental (finished runs are skipped)" % data), line

    points = {
        "before the first checkpoint of the second run": lambda: osp.isfile(osp.join(runs[1], "launch.json")),
        "in the middle of the grid (second run, after its first epoch)": lambda: _whole_epochs(runs[1]) >= 1,
        "right after the second run ended": lambda: run_state(runs[1], 3)[0] == "done",
    }
    for point, ready in points.items():
        launcher = _start(grid + ["--incremental"], tmp_path, "kill")
        _wait_for(ready, 240, point, launcher)
        _kill(launcher)

    code, err = _run(grid + ["--incremental"], tmp_path, "last")
    assert code == 0, err
    for run_dir in runs:
        assert _epochs(run_dir) == [0, 1, 2], run_dir
        assert run_state(run_dir, 3)[0] == "done"
    code, err = _run(grid + ["--incremental"], tmp_path, "again")
    assert code == 0, err
    assert "Nothing to start: every run is done" in (tmp_path / "again.out").read_text()


def test_two_incremental_commands_at_once_never_train_the_same_run(tmp_path):
    """Two copies of the same --incremental grid started together: each run is trained by exactly one of
    them (the run lock is taken before deciding), and every run ends with each epoch once."""
    data = str(tmp_path / "data")
    grid = ["ppo"] + TINY + ["--epochs", "2", "--seed", "0", "10", "20", "--exp_name", "pair", "--data_dir", data,
                             "--incremental"]
    first, second = _start(grid, tmp_path, "one"), _start(grid, tmp_path, "two")
    for process, name in ((first, "one"), (second, "two")):
        code, err = _finish(process, tmp_path, name)
        assert code == 0, err
    trained = {}
    for name in ("one", "two"):
        for line in (tmp_path / (name + ".out")).read_text().splitlines():
            if line.startswith("Results go to:"):   # the banner of each run a command starts
                trained.setdefault(line.split(":", 1)[1].strip(), []).append(name)
    runs = [osp.join(data, "pair", "pair_s%d" % seed) for seed in (0, 10, 20)]
    assert sorted(trained) == runs and all(len(by) == 1 for by in trained.values()), trained
    for run_dir in runs:
        assert _epochs(run_dir) == [0, 1]


# ----------------------------------------------------------------------------------------------------------
# Usage errors are answered before torch is imported
# ----------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("args, words", [
    (["nosuchalgo"], "unknown algorithm 'nosuchalgo'"),
    (["ppo", "--env", "CartPole-v1", "--clip", "0.1"], "did you mean --clip_ratio?"),
    (["ppo", "--env", "CartPole-v1", "--epochs", "ten"], "--epochs expects a whole number"),
    (["ppo", "--epochs", "3"], "say which environment"),
    (["sac", "--env", "Pendulum-v1", "--cpu", "2"], "sac runs in a single process"),
])
def test_usage_errors_do_not_import_torch(args, words, tmp_path):
    """The flags are checked against the algorithm's signature read from its source, so torch (seconds to
    import) is never loaded for a mistake: checked here by the modules loaded, not by a timer."""
    probe = ("import sys, runpy; sys.argv = ['spinup_lite.run'] + %r\n"
             "try:\n    runpy.run_module('spinup_lite.run', run_name='__main__')\n"
             "except SystemExit as exit:\n    code = exit.code\n"
             "print('torch' in sys.modules, code)\n" % (args,))
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=REPO_ROOT,
                            env=dict(os.environ, PYTHONPATH=REPO_ROOT), timeout=120)
    assert result.stdout.split() == ["False", "2"], (result.stdout, result.stderr)
    assert words in result.stderr and len(result.stderr.splitlines()) == 1, result.stderr
