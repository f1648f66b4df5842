import json
import os
import random

import gymnasium as gym
import numpy as np
import pytest
import torch
from torch import nn

from spinup_lite.utils import logx
from spinup_lite.utils.errors import UserError
from spinup_lite.utils.logx import EpochLogger, Logger


def read_progress(path):
    with open(path) as f:
        lines = [ln.rstrip("\n").split("\t") for ln in f if ln.strip()]
    return lines[0], lines[1:]


def log_epochs(logger, epochs, start=0):
    for epoch in range(start, start + epochs):
        logger.store(EpRet=[1.0, 2.0, 3.0])
        logger.store(EpRet=np.float32(6.0))
        logger.log_tabular("Epoch", epoch)
        logger.log_tabular("EpRet", with_min_and_max=True)
        logger.log_tabular("EpLen", 10 * epoch)
        logger.dump_tabular()


def test_epoch_logger_statistics_and_progress_file(tmp_path, capsys):
    logger = EpochLogger(output_dir=str(tmp_path), exp_name="unit")
    log_epochs(logger, 2)
    header, rows = read_progress(tmp_path / "progress.txt")
    assert header == ["Epoch", "AverageEpRet", "StdEpRet", "MaxEpRet", "MinEpRet", "EpLen"]
    assert len(rows) == 2
    values = [float(v) for v in rows[1]]
    assert values[0] == 1
    assert values[1] == pytest.approx(3.0)
    assert values[2] == pytest.approx(np.std([1, 2, 3, 6]))
    assert values[3:5] == [6.0, 1.0]
    out = capsys.readouterr().out
    assert "AverageEpRet" in out and "|" in out


def test_average_only_and_get_stats(tmp_path):
    logger = EpochLogger(output_dir=str(tmp_path))
    logger.store(VVals=np.array([[1.0, 3.0], [5.0, 7.0]]))
    mean, std, lo, hi = logger.get_stats("VVals")
    assert (mean, lo, hi) == (4.0, 1.0, 7.0)
    assert std == pytest.approx(np.std([1, 3, 5, 7]))
    logger.log_tabular("VVals", average_only=True)
    logger.dump_tabular()
    header, rows = read_progress(tmp_path / "progress.txt")
    assert header == ["VVals"] and float(rows[0][0]) == 4.0


def test_stats_of_nothing_stored_are_nan_not_a_crash(tmp_path):
    logger = EpochLogger(output_dir=str(tmp_path))
    logger.log_tabular("EpRet", with_min_and_max=True)
    logger.dump_tabular()
    _, rows = read_progress(tmp_path / "progress.txt")
    assert all(v == "nan" for v in rows[0])


def test_new_key_after_first_row_is_refused(tmp_path):
    logger = Logger(output_dir=str(tmp_path))
    logger.log_tabular("A", 1)
    logger.dump_tabular()
    with pytest.raises(KeyError, match="same keys every epoch"):
        logger.log_tabular("B", 2)


def test_key_logged_twice_is_refused(tmp_path):
    logger = Logger(output_dir=str(tmp_path))
    logger.log_tabular("A", 1)
    with pytest.raises(KeyError, match="twice"):
        logger.log_tabular("A", 2)


def test_save_config_keeps_what_json_cannot_hold_as_strings(tmp_path):
    logger = Logger(output_dir=str(tmp_path), exp_name="cfg")
    logger.save_config(dict(lr=1e-3, sizes=(64, 64), act=nn.ReLU, fn=lambda x: x, arr=np.arange(3),
                            nested=dict(k=np.float32(0.5))))
    config = json.loads((tmp_path / "config.json").read_text())
    assert config["exp_name"] == "cfg"
    assert config["sizes"] == [64, 64]
    assert config["act"] == "torch.nn.modules.activation.ReLU"
    assert "lambda" in config["fn"]
    assert config["arr"] == [0, 1, 2]
    assert config["nested"]["k"] == 0.5


class TinyActorCritic(nn.Module):
    """Smallest module with the actor-critic constructor signature, for save/load tests."""

    def __init__(self, observation_space, action_space, hidden_sizes=(8,), activation=nn.Tanh):
        super().__init__()
        self.net = nn.Sequential(nn.Linear(observation_space.shape[0], hidden_sizes[0]), activation(),
                                 nn.Linear(hidden_sizes[0], action_space.n))

    def act(self, obs, deterministic=False):
        with torch.no_grad():
            return self.net(obs).argmax(-1).numpy()


def test_model_round_trip_without_pickle(tmp_path):
    env = gym.make("CartPole-v1")
    ac = TinyActorCritic(env.observation_space, env.action_space, hidden_sizes=(5,), activation=nn.ReLU)
    logger = Logger(output_dir=str(tmp_path))
    logger.setup_pytorch_saver(ac, env.observation_space, env.action_space,
                               dict(hidden_sizes=(5,), activation=nn.ReLU))
    logger.save_state({"env": env})
    logger.save_state({"env": env}, itr=3)
    info = json.loads((tmp_path / "pyt_save" / "model_info.json").read_text())
    assert info["actor_critic"].endswith("test_logx.TinyActorCritic")
    assert json.loads((tmp_path / "env.json").read_text()) == dict(id="CartPole-v1", kwargs={},
                                                                  max_episode_steps=500)
    loaded = logx.load_actor_critic(str(tmp_path))
    assert isinstance(loaded.net[1], nn.ReLU)
    for a, b in zip(ac.parameters(), loaded.parameters()):
        assert torch.equal(a, b)
    assert logx.load_actor_critic(str(tmp_path), itr=3) is not None
    with pytest.raises(UserError, match="model7.pt does not exist"):
        logx.load_actor_critic(str(tmp_path), itr=7)
    rebuilt = logx.make_env_from_json(json.loads((tmp_path / "env.json").read_text()))
    assert rebuilt.spec.id == "CartPole-v1" and rebuilt.spec.max_episode_steps == 500


def test_load_from_a_folder_that_is_not_a_run(tmp_path):
    with pytest.raises(UserError, match="model_info.json"):
        logx.load_actor_critic(str(tmp_path))


def test_env_without_spec_is_not_saved_but_warned_about(tmp_path, capsys):
    logger = Logger(output_dir=str(tmp_path))
    env = gym.make("CartPole-v1").unwrapped
    env.spec = None
    logger.save_state({"env": env})
    assert not (tmp_path / "env.json").exists()
    assert "cannot rebuild" in capsys.readouterr().out


def test_checkpoint_round_trip_restores_rngs_and_data(tmp_path):
    env = gym.make("CartPole-v1")
    env.reset(seed=3)
    env.action_space.seed(3)
    logger = EpochLogger(output_dir=str(tmp_path))
    log_epochs(logger, 1)
    torch.manual_seed(1)
    np.random.seed(1)
    random.seed(1)
    logger.save_checkpoint(dict(epoch=0, buf=np.arange(4, dtype=np.float32), net=nn.Linear(2, 2).state_dict()),
                           env=env)
    expected = (torch.rand(3), np.random.rand(3), random.random(), env.unwrapped.np_random.random(),
                env.action_space.sample())
    # Scramble every stream, then resume.
    torch.manual_seed(99)
    np.random.seed(99)
    random.seed(99)
    env.reset(seed=99)
    env.action_space.seed(99)
    resumed = EpochLogger(output_dir=str(tmp_path), resume=True)
    state = resumed.load_checkpoint(env=env)
    assert state["epoch"] == 0
    assert torch.equal(state["buf"], torch.arange(4, dtype=torch.float32))
    assert set(state["net"]) == {"weight", "bias"}
    got = (torch.rand(3), np.random.rand(3), random.random(), env.unwrapped.np_random.random(),
           env.action_space.sample())
    assert torch.equal(expected[0], got[0])
    np.testing.assert_array_equal(expected[1], got[1])
    assert expected[2:] == got[2:]


def test_resume_appends_rows_and_drops_rows_newer_than_the_checkpoint(tmp_path):
    logger = EpochLogger(output_dir=str(tmp_path))
    log_epochs(logger, 1)
    logger.save_checkpoint(dict(epoch=0))
    log_epochs(logger, 1, start=1)  # a "crash" after this row was written but before its checkpoint
    resumed = EpochLogger(output_dir=str(tmp_path), resume=True)
    assert resumed.load_checkpoint()["epoch"] == 0
    log_epochs(resumed, 2, start=1)
    header, rows = read_progress(tmp_path / "progress.txt")
    assert header[0] == "Epoch"
    assert [int(r[0]) for r in rows] == [0, 1, 2]


def test_resume_without_checkpoint_is_a_user_error(tmp_path):
    with pytest.raises(UserError, match="checkpoint.pt"):
        EpochLogger(output_dir=str(tmp_path), resume=True)


def test_checkpoint_write_is_atomic(tmp_path, monkeypatch):
    logger = EpochLogger(output_dir=str(tmp_path))
    logger.save_checkpoint(dict(epoch=0))

    def crash(obj, file):   # torch.save writes into the open tmp file
        file.write(b"half a file")
        raise KeyboardInterrupt

    monkeypatch.setattr(torch, "save", crash)
    with pytest.raises(KeyboardInterrupt):
        logger.save_checkpoint(dict(epoch=1))
    monkeypatch.undo()
    state = torch.load(os.path.join(tmp_path, "pyt_save", "checkpoint.pt"), weights_only=True)
    assert state["epoch"] == 0
    assert not os.path.exists(os.path.join(tmp_path, "pyt_save", "checkpoint.pt.tmp"))   # not left behind


# ----------------------------------------------------------------------------------------------------------
# Resuming after a crash in the middle of a row; damaged checkpoints
# ----------------------------------------------------------------------------------------------------------

def _progress_lines(path):
    with open(path) as f:
        return f.read().split("\n")


@pytest.mark.parametrize("fragment", ["1", "12\t", "12\t3.5\t1.0", "12\t3.5\t1.0\t6.0\t1.0\t12"])
def test_resume_drops_a_row_cut_short_and_keeps_exactly_the_checkpointed_epochs(tmp_path, fragment):
    """The crash hit while epoch 12's row was written: its fragment, whatever is left of it, is dropped.

    A fragment ``1`` would read as epoch 1, and the full-length one has every cell but no newline."""
    logger = EpochLogger(output_dir=str(tmp_path))
    log_epochs(logger, 12)
    logger.save_checkpoint(dict(epoch=11))
    logger.output_file.write(fragment.encode())   # the file is binary and unbuffered

    resumed = EpochLogger(output_dir=str(tmp_path), resume=True)
    assert resumed.load_checkpoint()["epoch"] == 11
    header, rows = read_progress(tmp_path / "progress.txt")
    assert [int(r[0]) for r in rows] == list(range(12))
    log_epochs(resumed, 2, start=12)
    lines = _progress_lines(tmp_path / "progress.txt")
    assert lines[-1] == ""  # ends with a newline
    cells = [line.split("\t") for line in lines[1:-1]]
    assert all(len(row) == len(header) for row in cells)
    assert [int(row[0]) for row in cells] == list(range(14))


def test_resume_with_a_header_cut_short_starts_the_file_again(tmp_path):
    logger = EpochLogger(output_dir=str(tmp_path))
    logger.save_checkpoint(dict(epoch=0))
    with open(tmp_path / "progress.txt", "w") as f:
        f.write("Epoch\tAverageEp")
    resumed = EpochLogger(output_dir=str(tmp_path), resume=True)
    resumed.load_checkpoint()
    log_epochs(resumed, 1, start=1)
    header, rows = read_progress(tmp_path / "progress.txt")
    assert header == ["Epoch", "AverageEpRet", "StdEpRet", "MaxEpRet", "MinEpRet", "EpLen"]
    assert [int(r[0]) for r in rows] == [1]


def test_the_rewrite_of_progress_is_atomic(tmp_path, monkeypatch):
    logger = EpochLogger(output_dir=str(tmp_path))
    log_epochs(logger, 2)
    logger.save_checkpoint(dict(epoch=0))
    before = (tmp_path / "progress.txt").read_text()

    def crash(src, dst):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", crash)
    with pytest.raises(KeyboardInterrupt):
        EpochLogger(output_dir=str(tmp_path), resume=True).load_checkpoint()
    assert (tmp_path / "progress.txt").read_text() == before


@pytest.mark.parametrize("how", ["truncated", "garbage"])
def test_a_damaged_checkpoint_is_a_user_error_naming_it(tmp_path, how):
    logger = EpochLogger(output_dir=str(tmp_path))
    logger.save_checkpoint(dict(epoch=0, buf=np.zeros(1000, dtype=np.float32)))
    path = os.path.join(str(tmp_path), "pyt_save", "checkpoint.pt")
    data = open(path, "rb").read()
    with open(path, "wb") as f:
        f.write(data[: len(data) // 2] if how == "truncated" else b"\x00garbage" * 10)
    for check in (lambda: logx.check_torch_file(path, "do X"),
                  lambda: EpochLogger(output_dir=str(tmp_path), resume=True).load_checkpoint()):
        with pytest.raises(UserError) as caught:
            check()
        assert path + " is damaged" in str(caught.value)
    assert "start it over" in str(caught.value)


# ----------------------------------------------------------------------------------------------------------
# The run folder's lock
# ----------------------------------------------------------------------------------------------------------

def test_loggers_of_one_process_share_the_lock_and_another_process_is_refused(tmp_path):
    import subprocess
    import sys

    first = EpochLogger(output_dir=str(tmp_path))
    again = EpochLogger(output_dir=str(tmp_path), resume=False)  # same process: shares the lock
    assert first._run_lock is again._run_lock
    with open(tmp_path / "run.lock") as f:
        assert f.readline().strip() == str(os.getpid())
    other = subprocess.run(
        [sys.executable, "-c", "import sys\nfrom spinup_lite.utils.logx import Logger\n"
         "from spinup_lite.utils.errors import UserError\n"
         "try:\n    Logger(output_dir=sys.argv[1])\nexcept UserError as err:\n    print(err); sys.exit(2)\n",
         str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert other.returncode == 2, other.stderr
    assert "is in use: process %d" % os.getpid() in other.stdout and "kill %d" % os.getpid() in other.stdout
