"""Tests of the returns benchmark's commands: bench/returns_suite.py and bench/sb3_returns.py.

The budgets' settings are checked without training. The commands themselves run their smoke budget on
CartPole-v1 or Pendulum-v1: a few hundred steps per run.
"""
import os
import os.path as osp
import signal
import subprocess
import sys
import time

import numpy
import pytest
import torch

from spinup_lite.utils.errors import UserError
from spinup_lite.utils.run_utils import run_state

from bench_scripts import load_bench_script

REPO = osp.dirname(osp.dirname(osp.dirname(osp.abspath(__file__))))
SUITE = osp.join(REPO, "bench", "returns_suite.py")
SB3_SUITE = osp.join(REPO, "bench", "sb3_returns.py")


def _load_suite():
    return load_bench_script("returns_suite")


def _command(script, *args):
    return [sys.executable, script] + list(args)


def _env():
    return dict(os.environ, SPINUP_LITE_WAIT="0")


def _progress(run_dir):
    """The lines of progress.txt (header first)."""
    with open(osp.join(run_dir, "progress.txt")) as f:
        return f.read().splitlines()


def _column(lines, name):
    column = lines[0].split("\t").index(name)
    return [float(line.split("\t")[column]) for line in lines[1:]]


# ----------------------------------------------------------------------------------------------------------
# The budgets: the published experiment's settings
# ----------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("budget, on_epochs, off_epochs, on_seeds, off_seeds", [
    ("course", 125, 10, 3, 3),      # 500k / 4000 and 100k / 10000 steps
    ("full", 750, 300, 3, 10),      # 3M steps
])
def test_budgets_give_the_benchmark_settings(tmp_path, budget, on_epochs, off_epochs, on_seeds, off_seeds):
    suite = _load_suite()
    data_dir = str(tmp_path / "bench")
    runs = []
    for grid, thunk in suite.build_grids(suite.BUDGETS[budget], suite.spinup_algorithms(), suite.ENVS):
        runs += grid.jobs(thunk, data_dir=data_dir)
    assert len(runs) == 3 * 5 * on_seeds + 3 * 5 * off_seeds
    names = {run.name for run in runs}
    assert {"ppo_hopper-v5", "vpg_ant-v5", "trpo_swimmer-v5", "sac_halfcheetah-v5", "td3_walker2d-v5"} <= names
    for run in runs:
        algo = run.function.__name__
        kwargs = run.kwargs
        assert run.output_dir == osp.join(data_dir, run.name, "%s_s%d" % (run.name, kwargs["seed"]))
        if algo in ("vpg", "trpo", "ppo"):
            assert kwargs["ac_kwargs"] == dict(hidden_sizes=(64, 32), activation=torch.nn.Tanh)
            assert (kwargs["steps_per_epoch"], kwargs["epochs"]) == (4000, on_epochs)
            assert set(kwargs) == {"env_name", "seed", "ac_kwargs", "steps_per_epoch", "epochs"}
        else:
            assert kwargs["ac_kwargs"] == dict(hidden_sizes=(400, 300), activation=torch.nn.ReLU)
            assert (kwargs["steps_per_epoch"], kwargs["epochs"]) == (10000, off_epochs)
            assert (kwargs["batch_size"], kwargs["num_test_episodes"]) == (100, 10)
    # Task after task, so that a suite stopped part-way leaves whole tasks for the page's aggregate.
    tasks_in_order = [run.kwargs["env_name"] for run in runs]
    assert tasks_in_order == sorted(tasks_in_order, key=list(suite.ENVS).index)
    seeds = {run.kwargs["seed"] for run in runs if run.function.__name__ == "sac"}
    assert len(seeds) == off_seeds


def test_zoo_budget_runs_dqn_at_the_zoo_settings_of_each_task(tmp_path):
    """The zoo budget: our dqn with 5 seeds and SB3's with 3, on the four tasks, each with its own length and
    the Zoo's settings for it; the MuJoCo families have no runs in it, and DQN none in the course budget."""
    suite = _load_suite()
    sb3 = load_bench_script("sb3_returns")
    algorithms = dict(suite.spinup_algorithms(), sb3_dqn=(suite.DISCRETE, sb3.sb3_dqn))
    runs = []
    for grid, thunk in suite.build_grids(suite.BUDGETS["zoo"], algorithms, suite.DISCRETE_ENVS):
        runs += grid.jobs(thunk, data_dir=str(tmp_path))
    names = [run.function.__name__ for run in runs]
    assert names.count("dqn") == 20 and names.count("sb3_dqn") == 12 and len(runs) == 32
    for run in runs:
        steps, settings = suite.zoo_dqn_settings(run.kwargs["env_name"])
        assert run.kwargs["steps_per_epoch"] * run.kwargs["epochs"] == steps
        assert {key: run.kwargs[key] for key in settings} == settings
        assert run.kwargs["ac_kwargs"] == dict(hidden_sizes=(256, 256), activation=torch.nn.ReLU)
        assert run.kwargs["seed"] in ((0, 10, 20, 30, 40) if run.function.__name__ == "dqn" else (0, 10, 20))
    course = suite.build_grids(suite.BUDGETS["course"], algorithms, suite.ENVS)
    assert not any(run.function.__name__ in ("dqn", "sb3_dqn") for grid, thunk in course
                   for run in grid.jobs(thunk, data_dir=str(tmp_path)))
    with pytest.raises(UserError, match="no settings for Pong-v5"):
        suite.BUDGETS["zoo"].settings(suite.DISCRETE, "Pong-v5")


def test_bad_environment_is_a_one_line_error():
    result = subprocess.run(_command(SUITE, "--budget", "smoke", "--envs", "Hoper-v5", "--status"),
                            capture_output=True, text=True, env=_env())
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "did you mean Hopper-v5" in result.stderr


# ----------------------------------------------------------------------------------------------------------
# Stopped with SIGKILL, started again: nothing lost, nothing done twice
# ----------------------------------------------------------------------------------------------------------

def test_killed_suite_continues_where_it_stopped(tmp_path, capfd, monkeypatch):
    """The suite that is killed is a real process (SIGKILL is the point). The two commands after it, to which no
    fault is made, call the suite's ``main`` in this process, as test_run_faults.py does: their training still
    runs in its own subprocess, whose output reaches the same file descriptors, but their launcher does not
    pay another interpreter start and torch import."""
    data_dir = str(tmp_path / "bench")
    epochs = 15
    args = ["--budget", "smoke", "--algos", "ppo", "--envs", "CartPole-v1", "--seeds", "0", "1",
            "--epochs", str(epochs), "--data_dir", data_dir]
    first, second = (osp.join(data_dir, "ppo_cartpole-v1", "ppo_cartpole-v1_s%d" % seed) for seed in (0, 1))
    log = open(str(tmp_path / "first.log"), "w")
    suite = subprocess.Popen(_command(SUITE, *args), stdout=log, stderr=subprocess.STDOUT, env=_env())
    try:
        # Wait until the first run is finished and the second has a checkpoint, but epochs still to go.
        deadline = time.time() + 240
        while time.time() < deadline and suite.poll() is None:
            state, done, _ = run_state(second, epochs)
            if (run_state(first, epochs)[0] == "done" and
                    osp.isfile(osp.join(second, "pyt_save", "checkpoint.pt")) and 2 <= done <= epochs - 3):
                break
            time.sleep(0.05)
        assert suite.poll() is None, "the suite ended before it could be stopped mid-way"
        suite.send_signal(signal.SIGKILL)
        suite.wait()
    finally:
        if suite.poll() is None:
            suite.kill()
        log.close()
    first_rows = _progress(first)
    assert _column(first_rows, "Epoch") == list(range(epochs))
    # The training subprocess died with the suite: its folder is not locked for long.
    deadline = time.time() + 20
    while run_state(second, epochs)[0] == "running" and time.time() < deadline:
        time.sleep(0.1)
    state, done, _ = run_state(second, epochs)
    assert state == "partial" and 2 <= done < epochs

    monkeypatch.setenv("OMP_NUM_THREADS", os.environ.get("OMP_NUM_THREADS", "1"))   # main() sets a default
    capfd.readouterr()
    code = _load_suite().main(args)
    again = capfd.readouterr()
    assert code == 0, again.out[-2000:] + again.err[-2000:]
    assert "done     ppo_cartpole-v1_s0" in again.out
    assert "left     ppo_cartpole-v1_s1" in again.out and "continues from its checkpoint" in again.out
    assert "ppo_cartpole-v1_s1 finished (continued from its checkpoint)" in again.out
    assert "Resuming from the end of epoch" in again.out
    assert _progress(first) == first_rows                 # the finished run was not touched
    second_rows = _progress(second)
    assert _column(second_rows, "Epoch") == list(range(epochs))   # every epoch once, in order
    assert _column(second_rows, "TotalEnvInteracts") == [200.0 * (epoch + 1) for epoch in range(epochs)]

    # A third time: nothing left to do.
    code = _load_suite().main(args)
    assert code == 0 and "Nothing to start" in capfd.readouterr().out


# ----------------------------------------------------------------------------------------------------------
# Stable-Baselines3 side by side
# ----------------------------------------------------------------------------------------------------------

def test_sb3_runs_write_progress_in_our_format_and_continue_from_their_checkpoint(tmp_path):
    """One epoch first, then the budget's two: the second command continues each run from its checkpoint
    (SB3's model, the replay buffer off-policy, and the step count), rather than starting it again."""
    pytest.importorskip("stable_baselines3", reason="bench/requirements.txt installs stable-baselines3")
    suite = _load_suite()
    data_dir = str(tmp_path / "bench")
    command = _command(SB3_SUITE, "--budget", "smoke", "--envs", "Pendulum-v1", "--data_dir", data_dir,
                       "--algos", "sb3_ppo", "sb3_sac", "sb3_td3")   # the matched settings (the Zoo's: below)
    runs = [("sb3-ppo", suite.ON_POLICY, 0), ("sb3-sac", suite.OFF_POLICY, 1), ("sb3-td3", suite.OFF_POLICY, 1)]
    temp = tmp_path / "tmp"   # the runs' temporary folder, to see that SB3 leaves nothing behind in it
    temp.mkdir()
    env = dict(_env(), TMPDIR=str(temp))
    first = subprocess.run(command + ["--epochs", "1"], capture_output=True, text=True, env=env)
    assert first.returncode == 0, first.stdout[-2000:] + first.stderr[-2000:]
    for algo, family, _ in runs:
        run_dir = osp.join(data_dir, "%s_pendulum-v1" % algo, "%s_pendulum-v1_s0" % algo)
        saved = sorted(os.listdir(osp.join(run_dir, "pyt_save")))
        expected = ["checkpoint.pt", "sb3_model_200.zip"]
        if family == suite.OFF_POLICY:   # off-policy runs also keep their replay buffer
            expected.insert(1, "sb3_buffer_200.npz")
            with numpy.load(osp.join(run_dir, "pyt_save", "sb3_buffer_200.npz")) as buffer:
                # stopped at its last epoch, SB3 stores no transition of the step that ended it
                assert len(buffer["observations"]) == int(buffer["pos"]) == 199
        assert saved == expected, (algo, saved)
        assert run_state(run_dir, 2)[:2] == ("partial", 1)

    result = subprocess.run(command, capture_output=True, text=True, env=env)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    assert result.stdout.count("continued from its checkpoint") == 3, result.stdout[-3000:]
    assert not [name for name in os.listdir(temp) if name.startswith("SB3-")]   # SB3's logger stayed off
    for algo, family, first_epoch in runs:
        name = "%s_pendulum-v1" % algo
        run_dir = osp.join(data_dir, name, name + "_s0")
        rows = _progress(run_dir)
        assert _column(rows, "Epoch") == [first_epoch, first_epoch + 1]
        assert _column(rows, "TotalEnvInteracts") == [200.0, 400.0]   # the step count went on from 200
        time_column = _column(rows, "Time")
        assert 0 < time_column[0] < time_column[1]
        assert "sb3_model_400.zip" in os.listdir(osp.join(run_dir, "pyt_save"))
        returns = _column(rows, suite.METRIC[family])
        # Pendulum's return per 200-step episode lies in [-16.3 * 200, 0].
        assert all(-3300 < value <= 0 for value in returns)
        assert {"AverageEpRet", "StdEpRet", "MaxEpRet", "MinEpRet", "Time"} <= set(rows[0].split("\t"))
        assert osp.isfile(osp.join(data_dir, name, name + "_s0", "config.json"))
        if family == suite.ON_POLICY:   # SB3's own diagnostics of each update are kept, under its names
            assert {"train/approx_kl", "train/clip_fraction", "train/value_loss", "train/n_updates"} <= set(
                rows[0].split("\t"))
            updates = _column(rows, "train/n_updates")
            # at most train_pi_iters (80) gradient epochs per update, counted over the whole run
            assert 0 < updates[0] <= 80 and updates[0] < updates[1] <= updates[0] + 80


def test_sb3_zoo_ppo_keeps_its_normalisation_across_a_resume(tmp_path):
    """The Zoo's PPO on Hopper-v5 (VecNormalize, 5 epochs per rollout, no KL stop): the running statistics of
    the observations are saved with the checkpoint and come back, so after a resume they have counted every
    step of the run, not only those after it."""
    pytest.importorskip("stable_baselines3", reason="bench/requirements.txt installs stable-baselines3")
    import pickle

    data_dir = str(tmp_path / "bench")
    command = _command(SB3_SUITE, "--budget", "smoke", "--algos", "sb3_ppo_zoo", "--data_dir", data_dir)
    first = subprocess.run(command + ["--epochs", "1"], capture_output=True, text=True, env=_env())
    assert first.returncode == 0, first.stdout[-2000:] + first.stderr[-2000:]
    run_dir = osp.join(data_dir, "sb3-ppo-zoo_hopper-v5", "sb3-ppo-zoo_hopper-v5_s0")
    assert "sb3_vecnormalize_200.pkl" in os.listdir(osp.join(run_dir, "pyt_save"))
    second = subprocess.run(command, capture_output=True, text=True, env=_env())
    assert second.returncode == 0 and "continued from its checkpoint" in second.stdout, second.stdout[-2000:]
    rows = _progress(run_dir)
    assert _column(rows, "TotalEnvInteracts") == [200.0, 400.0]
    assert _column(rows, "train/n_updates") == [5.0, 10.0]   # the Zoo's n_epochs=5 and no target_kl
    with open(osp.join(run_dir, "pyt_save", "sb3_vecnormalize_400.pkl"), "rb") as f:
        statistics = pickle.load(f).obs_rms
    # 400 steps and the first observation of each of the two launches (VecNormalize counts reset observations;
    # a run that had lost its statistics at the resume would count 200 + 1)
    assert statistics.count == pytest.approx(402, abs=0.01)


def test_finished_files_lists_only_the_finished_runs(tmp_path, capsys):
    suite = _load_suite()
    for seed, rows in ((0, 2), (10, 1)):          # seed 10 has trained 1 of its 2 epochs
        folder = tmp_path / "ppo_hopper-v5" / ("ppo_hopper-v5_s%d" % seed)
        folder.mkdir(parents=True)
        (folder / "config.json").write_text('{"epochs": 2}')
        (folder / "progress.txt").write_text("Epoch\tAverageEpRet\tTotalEnvInteracts\tTime\n" + "".join(
            "%d\t1.0\t%d\t1.0\n" % (i, 4000 * (i + 1)) for i in range(rows)))
    assert suite.main(["--budget", "course", "--data_dir", str(tmp_path), "--finished-files"]) == 0
    printed = [osp.abspath(line) for line in capsys.readouterr().out.split()]
    done = tmp_path / "ppo_hopper-v5" / "ppo_hopper-v5_s0"
    assert printed == [str(done / "progress.txt"), str(done / "config.json")]


def test_sb3_replay_buffer_comes_back_row_for_row(tmp_path):
    """The filled rows of SB3's replay buffer, and where it stands, survive a checkpoint (full or not)."""
    pytest.importorskip("stable_baselines3", reason="bench/requirements.txt installs stable-baselines3")
    import gymnasium as gym
    from stable_baselines3.common.buffers import ReplayBuffer

    sb3_returns = load_bench_script("sb3_returns")
    env = gym.make("Pendulum-v1")
    rng = numpy.random.default_rng(0)
    for added in (7, 13):                         # 13 steps wrap the 10-row buffer round
        saved = ReplayBuffer(10, env.observation_space, env.action_space, device="cpu")
        for _ in range(added):
            saved.add(rng.normal(size=(1, 3)), rng.normal(size=(1, 3)), rng.normal(size=(1, 1)),
                      rng.normal(size=1), rng.random(1) < 0.1, [{}])
        path = str(tmp_path / ("buffer_%d.npz" % added))
        sb3_returns._save_buffer(saved, path)
        loaded = ReplayBuffer(10, env.observation_space, env.action_space, device="cpu")
        sb3_returns._load_buffer(loaded, path)
        assert (loaded.pos, loaded.full) == (saved.pos, saved.full) == (added % 10, added > 10)
        for name in sb3_returns._BUFFER_ARRAYS:
            assert numpy.array_equal(getattr(loaded, name), getattr(saved, name)), name


def test_sb3_zoo_settings_cover_the_two_tasks_and_refuse_others():
    """The Zoo tables hold Hopper-v5 and HalfCheetah-v5 (the v4 entries); any other task is a one-line error
    before anything trains (SAC's and TD3's settings are the Zoo's MuJoCo defaults, not for Pendulum)."""
    pytest.importorskip("stable_baselines3", reason="bench/requirements.txt installs stable-baselines3")
    sb3_returns = load_bench_script("sb3_returns")
    assert set(sb3_returns.ZOO_PPO) == {"Hopper-v5", "HalfCheetah-v5"}
    # Hopper-v4's entry of hyperparams/ppo.yml, field by field
    assert dict(zip(sb3_returns.ZOO_PPO_FIELDS, sb3_returns.ZOO_PPO["Hopper-v5"])) == dict(
        n_steps=512, batch_size=32, gamma=0.999, learning_rate=9.80828e-05, ent_coef=0.00229519, clip_range=0.2,
        n_epochs=5, gae_lambda=0.99, max_grad_norm=0.7, vf_coef=0.835671)
    import gymnasium as gym

    from spinup_lite.utils.errors import UserError

    assert sb3_returns._zoo_task(lambda: gym.make("Hopper-v5")) == "Hopper-v5"
    with pytest.raises(UserError, match="the RL Zoo settings here cover Hopper-v5, HalfCheetah-v5, not Pendulum-v1"):
        sb3_returns._zoo_task(lambda: gym.make("Pendulum-v1"))
