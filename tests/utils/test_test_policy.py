"""Tests for spinup_lite.utils.test_policy: loading a run folder, running episodes, videos and errors.

Run folders are written by the real EpochLogger around a tiny linear actor-critic (tests/utils/fake_run.py).
"""
import json
import os
import os.path as osp
import subprocess
import sys

import numpy as np
import pytest
import torch

sys.path.insert(0, osp.dirname(osp.abspath(__file__)))   # so that `import fake_run` works in any pytest mode
import fake_run  # noqa: E402

from spinup_lite.utils import test_policy as tp  # noqa: E402
from spinup_lite.utils.errors import UserError  # noqa: E402

ROOT = osp.dirname(osp.dirname(osp.dirname(osp.abspath(__file__))))


@pytest.fixture
def cartpole_run(tmp_path):
    run_dir = tmp_path / "fake_cartpole_s0"
    fake_run.write_policy_run(run_dir, "CartPole-v1", snapshots=(3,))
    return str(run_dir)


@pytest.fixture(autouse=True)
def _fresh_call_record():
    fake_run.FakeActorCritic.deterministic_calls.clear()
    yield


@pytest.fixture(autouse=True)
def _test_episodes_log_to_tmp(tmp_path, monkeypatch):
    """run_policy's own logger writes to <tmp>/experiments/... by default; keep tests inside tmp_path."""
    monkeypatch.setattr(tp, "default_log_dir", lambda: str(tmp_path / "test_log"))


def read_progress(path):
    with open(path) as f:
        header, row = [line.rstrip("\n").split("\t") for line in f][:2]
    return dict(zip(header, map(float, row)))


def test_load_and_run_policy_returns_consistent_episodes(cartpole_run, tmp_path, capsys):
    env, get_action = tp.load_policy(cartpole_run)
    assert env.spec.id == "CartPole-v1" and env.spec.max_episode_steps == 500
    action = get_action(np.zeros(4, dtype=np.float32))
    assert env.action_space.contains(action)
    returns, lengths = tp.run_policy(env, get_action, num_episodes=3, render=False, seed=1,
                                     output_dir=str(tmp_path / "log"))
    assert len(returns) == len(lengths) == 3
    # CartPole pays 1 per step, so each return equals its length.
    assert returns == [float(n) for n in lengths]
    assert all(1 <= n <= 500 for n in lengths)
    out = capsys.readouterr().out
    assert out.count("Episode ") == 3
    assert "Episode 2 \t EpRet %.3f \t EpLen %d" % (returns[2], lengths[2]) in out
    logged = read_progress(tmp_path / "log" / "progress.txt")
    assert logged["AverageEpRet"] == pytest.approx(np.mean(returns))
    assert logged["EpLen"] == pytest.approx(np.mean(lengths))
    # The same seed repeats the same episodes.
    again, _ = tp.run_policy(env, get_action, num_episodes=3, render=False, seed=1, output_dir=str(tmp_path / "log2"))
    assert again == returns


def test_max_ep_len_cuts_episodes(cartpole_run):
    env, get_action = tp.load_policy(cartpole_run)
    # A CartPole pole cannot fall within 5 steps from its near-upright start, so every episode is cut.
    _, lengths = tp.run_policy(env, get_action, max_ep_len=5, num_episodes=4, render=False, seed=0)
    assert lengths == [5, 5, 5, 5]


def test_command_line_norender(cartpole_run, capsys):
    returns, lengths = tp.main([cartpole_run, "-n", "2", "-nr", "--seed", "3"])
    assert len(returns) == 2 and returns == [float(n) for n in lengths]
    assert set(fake_run.FakeActorCritic.deterministic_calls) == {False}
    assert len(fake_run.FakeActorCritic.deterministic_calls) == sum(lengths)
    assert capsys.readouterr().out.count("Episode ") == 2


def test_command_line_len_limit(cartpole_run):
    _, lengths = tp.main([cartpole_run, "-n", "3", "-nr", "-l", "4"])
    assert lengths == [4, 4, 4]


def test_deterministic_flag_reaches_the_policy(cartpole_run):
    tp.main([cartpole_run, "-n", "1", "-nr", "-d"])
    assert fake_run.FakeActorCritic.deterministic_calls
    assert set(fake_run.FakeActorCritic.deterministic_calls) == {True}


def test_itr_selects_the_snapshot(cartpole_run):
    # Make the two snapshots disagree: model3.pt always pushes left (0), model.pt always right (1).
    save_dir = osp.join(cartpole_run, "pyt_save")
    for name, favoured in (("model3.pt", 0), ("model.pt", 1)):
        state = torch.load(osp.join(save_dir, name), weights_only=True)
        state["linear.weight"].zero_()
        state["linear.bias"].copy_(torch.tensor([1.0, -1.0] if favoured == 0 else [-1.0, 1.0]))
        torch.save(state, osp.join(save_dir, name))
    obs = np.zeros(4, dtype=np.float32)
    assert int(tp.load_get_action(cartpole_run, itr=3, deterministic=True)(obs)) == 0
    assert int(tp.load_get_action(cartpole_run, itr=-1, deterministic=True)(obs)) == 1
    assert int(tp.load_get_action(cartpole_run, itr="last", deterministic=True)(obs)) == 1


def test_missing_snapshot_lists_the_saved_ones(cartpole_run):
    with pytest.raises(UserError, match=r"model5\.pt does not exist; saved snapshots are: model\.pt, model3\.pt"):
        tp.main([cartpole_run, "-i", "5", "-nr"])


def test_gif_video_has_one_frame_per_step_and_reset(cartpole_run, tmp_path):
    from PIL import Image

    video = tmp_path / "videos" / "agent.gif"
    _, lengths = tp.main([cartpole_run, "-n", "2", "-l", "12", "--video", str(video)])
    with Image.open(video) as gif:
        assert gif.format == "GIF"
        assert gif.size == (600, 400)
        # Pillow merges identical consecutive frames, so at most (steps + resets) frames, and surely > 1.
        assert 1 < gif.n_frames <= sum(lengths) + len(lengths)


def test_mp4_video(cartpole_run, tmp_path):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg", reason="imageio-ffmpeg is not installed")
    video = tmp_path / "agent.mp4"
    _, lengths = tp.main([cartpole_run, "-n", "1", "-l", "20", "--video", str(video)])
    n_frames, _ = imageio_ffmpeg.count_frames_and_secs(str(video))
    assert n_frames == sum(lengths) + 1


def test_video_needs_rgb_array_env(cartpole_run, tmp_path):
    env, get_action = tp.load_policy(cartpole_run)          # made with no render mode
    with pytest.raises(UserError, match=r"render_mode='rgb_array'"):
        tp.run_policy(env, get_action, num_episodes=1, video=str(tmp_path / "a.gif"))


def test_bad_video_extension(cartpole_run, tmp_path):
    with pytest.raises(UserError, match=r"cannot record a video as '.*a\.avi'; use a file name ending in \.gif or \.mp4"):
        tp.main([cartpole_run, "--video", str(tmp_path / "a.avi")])


def test_no_display_falls_back_to_no_window(cartpole_run, monkeypatch, capsys):
    monkeypatch.setattr(tp.sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    returns, _ = tp.main([cartpole_run, "-n", "1"])
    assert len(returns) == 1
    assert "no display found" in capsys.readouterr().out


def test_window_that_fails_to_open_falls_back(tmp_path, monkeypatch, capsys):
    run_dir = str(tmp_path / "no_window_run")
    fake_run.write_policy_run(run_dir, "FakeNoWindow-v0")
    monkeypatch.setattr(tp.sys, "platform", "linux")
    monkeypatch.setenv("DISPLAY", ":99")
    returns, lengths = tp.main([run_dir, "-n", "2"])
    assert lengths == [10, 10]
    assert "could not open a window (cannot open a window: no viewer library)" in capsys.readouterr().out


def test_choose_render_mode(monkeypatch):
    monkeypatch.setattr(tp.sys, "platform", "linux")
    monkeypatch.setenv("DISPLAY", ":99")
    assert tp.choose_render_mode("CartPole-v1", window=True, video=None) == "human"
    assert tp.choose_render_mode("CartPole-v1", window=False, video=None) is None
    assert tp.choose_render_mode("CartPole-v1", window=True, video="a.gif") == "rgb_array"
    monkeypatch.delenv("DISPLAY")
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert tp.choose_render_mode("CartPole-v1", window=True, video=None) is None


def test_missing_env_json(cartpole_run, capsys):
    os.remove(osp.join(cartpole_run, "env.json"))
    env, get_action = tp.load_policy(cartpole_run)
    assert env is None and callable(get_action)
    assert "has no env.json" in capsys.readouterr().out
    with pytest.raises(UserError, match=r"load_policy.*run_policy\(your_env, get_action\)"):
        tp.run_policy(env, get_action)
    with pytest.raises(UserError, match=r"has no env\.json.*load_policy\(.*run_policy\(your_env, get_action\)"):
        tp.main([cartpole_run, "-nr"])


def test_unregistered_env_id(cartpole_run):
    with open(osp.join(cartpole_run, "env.json"), "w") as f:
        json.dump(dict(id="MyPrivateEnv-v0", kwargs={}, max_episode_steps=None), f)
    with pytest.raises(UserError, match=r"cannot make the environment 'MyPrivateEnv-v0'.*import that package.*"
                                        r"run_policy\(your_env, get_action\)"):
        tp.main([cartpole_run, "-nr"])


def test_not_a_run_folder(tmp_path, cartpole_run):
    with pytest.raises(UserError, match="does not exist"):
        tp.main([str(tmp_path / "nope"), "-nr"])
    (tmp_path / "empty").mkdir()
    with pytest.raises(UserError, match="is not a run folder: it has no pyt_save/model_info.json"):
        tp.main([str(tmp_path / "empty"), "-nr"])
    # The experiment folder above the run folder: point at the run inside.
    with pytest.raises(UserError, match=r"is not a run folder itself but contains 1: .*fake_cartpole_s0"):
        tp.main([str(tmp_path), "-nr"])


def test_bad_counts():
    with pytest.raises(UserError, match="-n/--episodes must be at least 1"):
        tp.main(["whatever", "-n", "0"])
    with pytest.raises(UserError, match="-l/--len must be 0"):
        tp.main(["whatever", "-l", "-3"])


def test_module_command_prints_one_line_error(tmp_path):
    result = subprocess.run([sys.executable, "-m", "spinup_lite.utils.test_policy", str(tmp_path / "nope")],
                            cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    assert result.stderr.strip().count("\n") == 0
    assert result.stderr.startswith("spinup_lite: error: ") and "does not exist" in result.stderr


def _egl_problem():
    """None when MuJoCo can render offscreen with EGL here, else the reason (shown in the skip message)."""
    probe = ("import gymnasium as gym; e = gym.make('InvertedPendulum-v5', render_mode='rgb_array'); "
             "e.reset(seed=0); print(e.render().shape)")
    env = dict(os.environ, MUJOCO_GL="egl")
    try:
        result = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True, timeout=120)
    except subprocess.TimeoutExpired:
        return "the EGL probe timed out"
    if result.returncode != 0:
        lines = (result.stderr.strip() or "no output").splitlines()
        return "MuJoCo EGL rendering unavailable (apt install libegl1 libegl-mesa0): %s" % lines[-1]
    return None


def test_mujoco_video_sets_mujoco_gl_itself(tmp_path):
    problem = _egl_problem()
    if problem is not None:
        pytest.skip(problem)
    run_dir = tmp_path / "pendulum_run"
    fake_run.write_policy_run(run_dir, "InvertedPendulum-v5")
    video = tmp_path / "pendulum.gif"
    env = fake_run.subprocess_env()
    env.pop("MUJOCO_GL", None)         # the command must set it before mujoco is imported
    result = subprocess.run([sys.executable, "-m", "spinup_lite.utils.test_policy", str(run_dir), "-n", "1",
                             "-l", "8", "--video", str(video)],
                            cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "MUJOCO_GL=egl" in result.stdout
    from PIL import Image

    with Image.open(video) as gif:
        assert 1 < gif.n_frames <= 9
        assert gif.size == (480, 480)


def test_end_to_end_on_a_real_ppo_run(tmp_path):
    """Train PPO for one tiny epoch on CartPole, then watch it and plot it, as a new user would."""
    import gymnasium as gym

    from spinup_lite import ppo
    from spinup_lite.utils import plot

    run_dir = str(tmp_path / "ppo_e2e" / "ppo_e2e_s0")
    ppo(lambda: gym.make("CartPole-v1"), ac_kwargs=dict(hidden_sizes=(8,)), steps_per_epoch=200, epochs=1,
        train_pi_iters=2, train_v_iters=2, logger_kwargs=dict(output_dir=run_dir, exp_name="ppo_e2e"))
    returns, lengths = tp.main([run_dir, "-n", "3", "-nr", "-d", "--seed", "0"])
    assert len(returns) == 3 and returns == [float(n) for n in lengths]
    # Deterministic (argmax) policy and a fixed seed: watching twice gives the same episodes.
    assert tp.main([run_dir, "-n", "3", "-nr", "-d", "--seed", "0"])[0] == returns
    video = tmp_path / "ppo.gif"
    tp.main([run_dir, "-n", "1", "-l", "5", "--video", str(video)])
    assert video.stat().st_size > 0
    fig, = plot.make_plots([str(tmp_path / "ppo_e")], save=str(tmp_path / "ppo.png"))
    line, = fig.axes[0].get_lines()
    assert line.get_label() == "ppo_e2e"
    assert list(line.get_xdata()) == [200]
    assert (tmp_path / "ppo.png").read_bytes()[:4] == b"\x89PNG"


# ----------------------------------------------------------------------------------------------------------
# Actions are clipped to a Box's bounds where training clips them
# ----------------------------------------------------------------------------------------------------------

class _RecordingBoxEnv:
    """A 5-step env with actions in [-1, 2] x [0, 0.5] that records every action ``step`` receives."""

    def __init__(self):
        import gymnasium as gym

        self.action_space = gym.spaces.Box(np.array([-1.0, 0.0], dtype=np.float32),
                                           np.array([2.0, 0.5], dtype=np.float32))
        self.observation_space = gym.spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        self.render_mode, self.metadata, self.received, self.steps = None, {}, [], 0

    def reset(self, seed=None, options=None):
        self.steps = 0
        return np.zeros(3, dtype=np.float32), {}

    def step(self, action):
        self.received.append(np.array(action, copy=True))
        self.steps += 1
        return np.zeros(3, dtype=np.float32), 0.0, self.steps >= 5, False, {}


def test_box_actions_reach_the_env_clipped_like_in_training(tmp_path):
    """run_policy sends the env what on_policy.collect_epoch sends it: the raw action clipped to the bounds."""
    from spinup_lite.algos import on_policy

    raw = [np.array([5.0, -3.0]), np.array([-7.5, 0.25]), np.array([1.0, 9.0]), np.array([0.0, 0.0])]
    policy = iter(raw * 2)
    env = _RecordingBoxEnv()
    tp.run_policy(env, lambda obs: next(policy), num_episodes=1, max_ep_len=4, render=False,
                  output_dir=str(tmp_path / "log"))
    expected = [np.clip(a, env.action_space.low, env.action_space.high) for a in raw]
    np.testing.assert_array_equal(np.array(env.received), np.array(expected))
    assert [list(a) for a in expected] == [[2.0, 0.0], [-1.0, 0.25], [1.0, 0.5], [0.0, 0.0]]

    # The training loop clips the same way: a real Gaussian actor-critic, widened so that most of its
    # actions fall outside the bounds; the env receives the buffer's raw actions, clipped.
    from spinup_lite.algos.vpg.core import MLPActorCritic

    torch.manual_seed(0)
    training_env = _RecordingBoxEnv()
    ac = MLPActorCritic(training_env.observation_space, training_env.action_space, hidden_sizes=(4,))
    with torch.no_grad():
        ac.pi.log_std.fill_(2.0)  # std of about 7 around bounds of width 3 and 0.5
    buf = on_policy.GAEBuffer((3,), (2,), size=20)
    on_policy.collect_epoch(training_env, ac, buf, tp.EpochLogger(output_dir=str(tmp_path / "train")), 20)
    raw_training = buf.act_buf.astype(np.float64)
    assert sum(not training_env.action_space.contains(a) for a in buf.act_buf) > 10
    np.testing.assert_allclose(np.array(training_env.received),
                               np.clip(raw_training, training_env.action_space.low, training_env.action_space.high),
                               rtol=0, atol=1e-6)

    # And run_policy, given those very actions, sends the env the very same values.
    replay = iter(list(raw_training))
    evaluation_env = _RecordingBoxEnv()
    tp.run_policy(evaluation_env, lambda obs: next(replay), num_episodes=4, render=False,
                  output_dir=str(tmp_path / "log2"))
    np.testing.assert_allclose(np.array(evaluation_env.received), np.array(training_env.received), rtol=0, atol=1e-6)


def test_discrete_actions_are_not_changed(cartpole_run, tmp_path):
    env, get_action = tp.load_policy(cartpole_run)
    sent = []
    real_step = env.step
    env.step = lambda action: (sent.append(action), real_step(action))[1]
    tp.run_policy(env, lambda obs: np.int64(1), num_episodes=1, render=False, output_dir=str(tmp_path / "log"))
    assert sent and all(type(a) is np.int64 and a == 1 for a in sent)


# ----------------------------------------------------------------------------------------------------------
# A damaged model file is one line that says what to do
# ----------------------------------------------------------------------------------------------------------

def _damage(path, how):
    data = open(path, "rb").read()
    with open(path, "wb") as f:
        f.write(data[:len(data) // 2] if how == "truncated" else b"not a torch file at all")


@pytest.mark.parametrize("how", ["truncated", "garbage"])
def test_damaged_model_file_names_it_and_the_other_snapshots(cartpole_run, how, capsys):
    from spinup_lite import run

    _damage(osp.join(cartpole_run, "pyt_save", "model.pt"), how)
    with pytest.raises(UserError) as caught:
        tp.load_policy(cartpole_run)
    message = str(caught.value)
    assert osp.join(cartpole_run, "pyt_save", "model.pt") + " is damaged" in message
    assert "model3.pt" in message and "--itr" in message
    # The command: one line on stderr, exit 2; the earlier snapshot it suggests does load.
    assert run.main(["test_policy", cartpole_run, "-n", "1", "-nr"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("spinup_lite: error: ") and "model.pt is damaged" in err
    assert run.main(["test_policy", cartpole_run, "-n", "1", "-nr", "--itr", "3"]) == 0


def test_damaged_only_snapshot_says_train_again(tmp_path):
    run_dir = str(tmp_path / "single_s0")
    fake_run.write_policy_run(run_dir, "CartPole-v1")
    _damage(osp.join(run_dir, "pyt_save", "model.pt"), "truncated")
    with pytest.raises(UserError, match="model.pt is damaged .*; train the run again"):
        tp.load_policy(run_dir)


def test_damaged_model_info_json(cartpole_run):
    with open(osp.join(cartpole_run, "pyt_save", "model_info.json"), "w") as f:
        f.write('{"actor_critic": "fake_run.FakeActorCr')
    with pytest.raises(UserError, match="model_info.json is damaged"):
        tp.load_policy(cartpole_run)
