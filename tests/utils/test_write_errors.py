"""A full disk, a read-only or vanished folder: one line naming the file, the cause, what was kept and how to
continue, and no row or checkpoint lost or written twice (spinup_lite.utils.write_errors and its users).

The faults are real: a small tmpfs (the tests run as root) that the test fills up while a run trains, the run
folder deleted under a running training, a file system remounted read-only. Where mounting is not possible
(not root, no mount command), the fault is injected at the write instead: the same code path sees the same
OSError, so the checks still run.
"""
import errno
import os
import os.path as osp
import shutil
import signal
import subprocess
import sys
import time

import pytest
import torch

sys.path.insert(0, osp.dirname(osp.abspath(__file__)))   # so that `import fake_run` works in any pytest mode
import fake_run  # noqa: E402

from spinup_lite import run  # noqa: E402
from spinup_lite.utils import logx, write_errors  # noqa: E402
from spinup_lite.utils.errors import UserError  # noqa: E402
from spinup_lite.utils.logx import EpochLogger  # noqa: E402
from spinup_lite.utils.run_utils import run_state  # noqa: E402

REPO_ROOT = osp.dirname(osp.dirname(osp.dirname(osp.abspath(__file__))))


def _mount_tmpfs(where, size):
    """Mount a tmpfs of ``size`` (e.g. '4m') at ``where``; returns the reason it is impossible, or None."""
    os.makedirs(where, exist_ok=True)
    if not sys.platform.startswith("linux") or os.geteuid() != 0 or shutil.which("mount") is None:
        return "mounting a tmpfs needs Linux and root"
    result = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=" + size, "tmpfs", where], capture_output=True,
                            text=True)
    return None if result.returncode == 0 else "mount failed: " + result.stderr.strip()


@pytest.fixture
def small_disk(tmp_path):
    """A 4 MB tmpfs, or None (with the reason printed) where none can be mounted."""
    where = str(tmp_path / "disk")
    reason = _mount_tmpfs(where, "4m")
    if reason is not None:
        print("no tmpfs (%s): the fault is injected at the write instead" % reason)
        yield None
        return
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", where], check=False)


def _fill(folder):
    """Write a file into ``folder`` until the file system has no byte left."""
    fd = os.open(osp.join(folder, "filler"), os.O_WRONLY | os.O_CREAT | os.O_APPEND)
    try:
        while True:
            os.write(fd, b"\0" * 65536)
    except OSError as err:
        assert err.errno == errno.ENOSPC
    finally:
        os.close(fd)


def _epochs(run_dir):
    with open(osp.join(run_dir, "progress.txt")) as f:
        lines = f.read().splitlines()
    column = lines[0].split("\t").index("Epoch")
    return [int(float(line.split("\t")[column])) for line in lines[1:]]


def _start(args, tmp_path):
    env = dict(os.environ, SPINUP_LITE_WAIT="0", PYTHONPATH=REPO_ROOT)
    return subprocess.Popen([sys.executable, "-m", "spinup_lite.run"] + args, stdout=open(tmp_path / "out", "w"),
                            stderr=open(tmp_path / "err", "w"), env=env, start_new_session=True)


def _finish(process, tmp_path):
    try:
        code = process.wait(timeout=240)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    return code, (tmp_path / "err").read_text()


def _wait_for(condition, process, what):
    deadline = time.time() + 240
    while not condition():
        assert process.poll() is None, "the run ended before %s" % what
        assert time.time() < deadline, "waited too long for %s" % what
        time.sleep(0.01)


TINY_PPO = ["ppo", "--env", "CartPole-v1", "--steps_per_epoch", "300", "--hid", "[8]", "--train_pi_iters", "2",
            "--train_v_iters", "2", "--exp_name", "d"]


# ----------------------------------------------------------------------------------------------------------
# A training that meets a full disk, for real, from the command line
# ----------------------------------------------------------------------------------------------------------

def test_a_disk_that_fills_up_mid_run_gives_one_line_and_resume_continues_exactly_once(small_disk, tmp_path,
                                                                                         monkeypatch):
    if small_disk is None:
        return _full_disk_injected(tmp_path, monkeypatch)
    run_dir = osp.join(small_disk, "d", "d_s0")
    launcher = _start(TINY_PPO + ["--epochs", "40", "--data_dir", small_disk], tmp_path)
    _wait_for(lambda: osp.isfile(osp.join(run_dir, "pyt_save", "checkpoint.pt")), launcher, "the first checkpoint")
    _fill(small_disk)
    code, err = _finish(launcher, tmp_path)

    assert code == 2, err
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    line = err.strip()
    assert line.startswith("spinup_lite: error: cannot write %s/" % run_dir) and ": the disk is full; " in line
    assert line.endswith("once there is space again, continue it with: python -m spinup_lite.run --resume %s"
                         % run_dir), line
    state, rows, _ = run_state(run_dir, 40)
    assert state == "partial"
    assert "kept in %s: %d whole row(s) of progress.txt and the checkpoint of epoch " % (run_dir, rows) in line
    kept_epoch = torch.load(osp.join(run_dir, "pyt_save", "checkpoint.pt"), weights_only=True)["epoch"]
    assert "the checkpoint of epoch %d;" % kept_epoch in line
    assert not osp.exists(osp.join(run_dir, "pyt_save", "checkpoint.pt.tmp"))   # removed, not left taking space

    os.remove(osp.join(small_disk, "filler"))
    launcher = _start(["--resume", run_dir, "--epochs", str(kept_epoch + 3)], tmp_path)
    code, err = _finish(launcher, tmp_path)
    assert code == 0, err
    assert _epochs(run_dir) == list(range(kept_epoch + 3))   # each epoch once: none lost, none twice


def _full_disk_injected(tmp_path, monkeypatch):
    """The same checks without a tmpfs: the checkpoint write of epoch 2 fails with ENOSPC."""
    real = write_errors.torch_save

    def full_at_epoch_2(obj, file):
        if isinstance(obj, dict) and obj.get("epoch") == 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        real(obj, file)

    monkeypatch.setattr(write_errors, "torch_save", full_at_epoch_2)
    logger = EpochLogger(output_dir=str(tmp_path / "run"))
    for epoch in range(3):
        logger.log_tabular("Epoch", epoch)
        logger.dump_tabular()
        if epoch < 2:
            logger.save_checkpoint(dict(epoch=epoch))
    with pytest.raises(UserError, match=r"checkpoint.pt: the disk is full; kept in .*: 3 whole row\(s\) of "
                                        r"progress.txt and the checkpoint of epoch 1; once there is space again"):
        logger.save_checkpoint(dict(epoch=2))


# ----------------------------------------------------------------------------------------------------------
# A run folder that vanishes, a file system that turns read-only
# ----------------------------------------------------------------------------------------------------------

def test_a_run_folder_deleted_mid_run_gives_one_line(tmp_path):
    data = str(tmp_path / "data")
    run_dir = osp.join(data, "d", "d_s0")
    launcher = _start(TINY_PPO + ["--epochs", "40", "--data_dir", data], tmp_path)
    _wait_for(lambda: osp.isfile(osp.join(run_dir, "pyt_save", "checkpoint.pt")), launcher, "the first checkpoint")
    shutil.rmtree(data)
    code, err = _finish(launcher, tmp_path)
    assert code == 2, err
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    assert ": its folder no longer exists (deleted, or unmounted?); nothing of this run is kept: its folder %s is " \
           "gone; start it again\n" % run_dir in err, err


def test_a_file_system_remounted_read_only_gives_one_line(small_disk, tmp_path, monkeypatch):
    """The logger's checkpoint on a file system that has become read-only (remounted while the progress file
    is closed: Linux refuses to remount a file system with a file open for writing)."""
    folder = small_disk or str(tmp_path / "rw")
    logger = EpochLogger(output_dir=folder)
    logger.log_tabular("Epoch", 0)
    logger.dump_tabular()
    logger.save_checkpoint(dict(epoch=0))
    logger.output_file.close()
    logger._run_lock.release()   # its lock file is open for writing too
    if small_disk is not None:
        subprocess.run(["mount", "-o", "remount,ro", small_disk], check=True)
    else:
        def read_only(*args, **kwargs):
            raise OSError(errno.EROFS, "Read-only file system")
        monkeypatch.setattr(logx, "open", read_only, raising=False)
    with pytest.raises(UserError) as caught:
        logger.save_checkpoint(dict(epoch=1))
    message = str(caught.value)
    assert message.startswith("cannot write %s: the file system is read-only; kept in %s: 1 whole row(s) of "
                              "progress.txt and the checkpoint of epoch 0; once it is writable again, continue"
                              % (osp.join(folder, "pyt_save", "checkpoint.pt"), folder)), message
    assert torch.load(osp.join(folder, "pyt_save", "checkpoint.pt"), weights_only=True)["epoch"] == 0


# ----------------------------------------------------------------------------------------------------------
# plot and test_policy writing their outputs
# ----------------------------------------------------------------------------------------------------------

def _no_space(*args, **kwargs):
    raise OSError(errno.ENOSPC, "No space left on device")


def test_plot_and_test_policy_on_a_full_disk_give_one_line_and_leave_no_partial_file(small_disk, tmp_path,
                                                                                    capfd, monkeypatch):
    run_dir = str(tmp_path / "fake_cartpole_s0")
    fake_run.write_policy_run(run_dir, "CartPole-v1")
    fake_run.write_progress_run(tmp_path / "curves" / "c_s0", dict(Epoch=[0, 1, 2], AverageEpRet=[1.0, 2.0, 3.0],
                                                                      TotalEnvInteracts=[10, 20, 30]))
    out = small_disk or str(tmp_path / "out")
    os.makedirs(out, exist_ok=True)
    if small_disk is not None:
        _fill(small_disk)
    else:
        import matplotlib.figure
        from PIL import Image
        monkeypatch.setattr(matplotlib.figure.Figure, "savefig", _no_space)
        monkeypatch.setattr(Image.Image, "save", _no_space)
    capfd.readouterr()
    for argv, path in ((["plot", str(tmp_path / "curves"), "--save", osp.join(out, "curves.png")],
                        osp.join(out, "curves.png")),
                       (["test_policy", run_dir, "-n", "1", "-l", "30", "--video", osp.join(out, "agent.gif")],
                        osp.join(out, "agent.gif"))):
        assert run.main(argv) == 2
        err = capfd.readouterr().err
        ours = [line for line in err.splitlines() if line.startswith("spinup_lite")]   # SDL may add a note
        assert "Traceback" not in err and len(ours) == 1, err
        assert ours[0].startswith("spinup_lite: error: cannot write %s: the disk is full; " % path), err
        assert not osp.exists(path)


def test_a_full_disk_before_the_run_starts_is_one_line_and_starts_nothing(small_disk, tmp_path, capfd,
                                                                          monkeypatch):
    """The launcher's own writes (the run lock, launch.json) on a full disk: one line, no training started."""
    data = small_disk or str(tmp_path / "data")
    os.makedirs(data, exist_ok=True)
    if small_disk is not None:
        _fill(small_disk)
    else:
        from spinup_lite.utils import run_lock
        monkeypatch.setattr(run_lock, "_command_line", _no_space)   # inside the write of the lock file
    capfd.readouterr()
    assert run.main(["ppo", "--env", "CartPole-v1", "--exp_name", "full", "--data_dir", data]) == 2
    err = capfd.readouterr().err
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    assert err.startswith("spinup_lite: error: cannot write %s/full/full_s0/" % data), err
    assert ": the disk is full; nothing was started; run it again once there is space again" in err, err
    assert not osp.exists(osp.join(data, "full", "full_s0", "progress.txt"))
