"""The bug switches of the debugging atlas: each one changes exactly what it claims, and nothing when off.

Every test computes the same quantity (advantages, a bootstrap, a stored ``done``, a target update, a loss,
a log-probability, a learning rate) once with the switch off and once with it on, on a hand-made input,
and checks both against the formula: the healthy one against the correct formula, the bugged one against
the bug's.
"""
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces

from spinup_lite import book
from spinup_lite.algos import off_policy, on_policy
from spinup_lite.algos.ddpg import core as ddpg_core
from spinup_lite.algos.ddpg.ddpg import compute_loss_q as ddpg_loss_q
from spinup_lite.algos.sac import core as sac_core
from spinup_lite.algos.vpg import core as vpg_core
from spinup_lite.debug import bugs
from spinup_lite.utils.errors import UserError
from spinup_lite.utils.logx import EpochLogger


@pytest.fixture(autouse=True)
def no_bugs_from_outside(monkeypatch):
    """Every test starts with no switch on, whatever the shell running the tests has set."""
    monkeypatch.delenv(bugs.ENV_VARIABLE, raising=False)
    monkeypatch.delenv("SPINUP_LITE_SHAPE_CHECKS", raising=False)


# --------------------------------------------------------------------------------------------------------
# The switches themselves
# --------------------------------------------------------------------------------------------------------

def test_every_switch_is_off_by_default_and_has_a_description_and_a_fix():
    assert bugs.active() == frozenset()
    assert len(bugs.BUGS) >= 8
    for name, (what, fix) in bugs.BUGS.items():
        assert not bugs.on(name)
        assert what and fix
        assert "``%s``" % name in bugs.__doc__, "%s is not documented in the module docstring" % name


def test_switched_on_is_scoped_and_the_environment_variable_works(monkeypatch):
    with bugs.switched_on("done_ignored"):
        assert bugs.on("done_ignored") and not bugs.on("advantage_sign_flipped")
    assert not bugs.on("done_ignored")
    monkeypatch.setenv(bugs.ENV_VARIABLE, "done_ignored, target_network_frozen")
    assert bugs.active() == {"done_ignored", "target_network_frozen"}
    with bugs.switched_on("done_ignored"):   # already on from the environment: still on after the block
        pass
    assert bugs.on("done_ignored")


def test_unknown_names_are_one_line_user_errors(monkeypatch):
    with pytest.raises(UserError, match="unknown bug switch 'advantage_sign'.*advantage_sign_flipped"):
        with bugs.switched_on("advantage_sign"):
            pass
    monkeypatch.setenv(bugs.ENV_VARIABLE, "done_ignored,frozen_target")
    with pytest.raises(UserError, match="'frozen_target' \\(from SPINUP_LITE_BUGS\\)"):
        bugs.active()
    with pytest.raises(KeyError):   # a hook with a typo in its name is the programmer's error, not the user's
        bugs.on("done_ignore")


def test_a_training_call_refuses_an_unknown_name_before_it_builds_anything(monkeypatch, tmp_path):
    from spinup_lite import ppo

    monkeypatch.setenv(bugs.ENV_VARIABLE, "lr_x100")
    with pytest.raises(UserError, match="unknown bug switch 'lr_x100'"):
        ppo(lambda: gym.make("CartPole-v1"), logger_kwargs=dict(output_dir=str(tmp_path / "run")))
    assert not (tmp_path / "run").exists()


def test_command_line_unknown_bug_is_one_line_and_help_does_not_advertise_switches():
    env = dict(__import__("os").environ, SPINUP_LITE_BUGS="no_such_bug")
    result = subprocess.run([sys.executable, "-m", "spinup_lite.run", "ppo", "--env", "CartPole-v1"],
                            env=env, capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "unknown bug switch 'no_such_bug'" in result.stderr
    assert "Traceback" not in result.stderr
    env.pop("SPINUP_LITE_BUGS")
    for argv in (["--help"], ["ppo", "--help"]):
        shown = subprocess.run([sys.executable, "-m", "spinup_lite.run", *argv], env=env, capture_output=True,
                               text=True, timeout=120).stdout
        assert shown and "bug" not in shown.lower(), argv


def test_train_once_keys_on_the_bugs_and_switches_them_on_only_during_training(monkeypatch, tmp_path):
    monkeypatch.setenv("SPINUP_LITE_BOOK_RUNS", str(tmp_path))
    seen = []

    def fake_train(env_fn, logger_kwargs, **kwargs):
        seen.append(bugs.active())

    book.train_once("r", fake_train, "CartPole-v1", quiet=True)
    book.train_once("r", fake_train, "CartPole-v1", quiet=True, bugs=("done_ignored",))
    book.train_once("r", fake_train, "CartPole-v1", quiet=True, bugs=("done_ignored",))   # reused: no call
    assert seen == [frozenset(), frozenset({"done_ignored"})]
    assert bugs.active() == frozenset()
    with pytest.raises(UserError, match="unknown bug switch"):
        book.train_once("r", fake_train, "CartPole-v1", quiet=True, bugs=("done_ignord",))


# --------------------------------------------------------------------------------------------------------
# On-policy: advantages, bootstraps, observations, learning rate
# --------------------------------------------------------------------------------------------------------

def _filled_buffer(rewards, last_val=0.0, gamma=0.9, lam=0.8):
    buf = on_policy.GAEBuffer((1,), (), len(rewards), gamma, lam)
    for r in rewards:
        buf.store(np.zeros(1), 0, r)
    buf.finish_path(np.full(len(rewards), 0.5), np.zeros(len(rewards)), last_val)
    return buf


def test_advantage_switches_change_exactly_the_advantages():
    rewards = [1.0, 0.0, 2.0, 5.0]
    raw = _filled_buffer(rewards).adv_buf.copy()
    normalized = (raw - raw.mean()) / (raw.std() + 1e-8)
    healthy = _filled_buffer(rewards).get()
    np.testing.assert_allclose(healthy["adv"].numpy(), normalized, rtol=1e-5)
    for bug, expected in (("advantage_sign_flipped", -normalized), ("advantage_not_normalized", raw)):
        with bugs.switched_on(bug):
            data = _filled_buffer(rewards).get()
        np.testing.assert_allclose(data["adv"].numpy(), expected, rtol=1e-5)
        for key in ("obs", "act", "ret", "logp"):   # nothing else moves
            assert torch.equal(data[key], healthy[key]), (bug, key)


class _ThreeSteps(gym.Env):
    """Reward 1 per step; the episode ends after 3 steps, terminated or truncated as asked."""

    def __init__(self, truncate):
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(1,), dtype=np.float32)
        self.action_space = spaces.Discrete(2)
        self.truncate, self.t = truncate, 0

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(1, dtype=np.float32), {}

    def step(self, action):
        self.t += 1
        end = self.t >= 3
        return np.full(1, self.t, dtype=np.float32), 1.0, end and not self.truncate, end and self.truncate, {}


class _Five(torch.nn.Module):
    def forward(self, obs):
        return torch.full(obs.shape[:-1], 5.0)


class _ValueFive(vpg_core.MLPActorCritic):
    """The default actor-critic with V(s) = 5 everywhere; it remembers the dtype of what it acts on."""

    def __init__(self, observation_space, action_space):
        super().__init__(observation_space, action_space, hidden_sizes=(4,))
        self.v = _Five()
        self.dtypes = set()

    def act(self, obs, deterministic=False):
        self.dtypes.add(obs.dtype)
        return super().act(obs.float(), deterministic)


def _rollout(truncate, gamma=0.5):
    env = _ThreeSteps(truncate)
    env.reset(seed=0)
    ac = _ValueFive(env.observation_space, env.action_space)
    buf = on_policy.GAEBuffer((1,), (), 6, gamma, lam=1.0)
    logger = EpochLogger.__new__(EpochLogger)   # only store() is used: no files
    logger.epoch_dict = {}
    on_policy.collect_epoch(env, ac, buf, logger, max_ep_len=100)
    return buf.ret_buf[:3].copy(), ac


@pytest.mark.parametrize("truncate, bug, bootstrapped", [
    (False, None, False), (True, None, True),                       # healthy: terminal 0, truncation V
    (True, "truncation_as_terminal", False), (False, "truncation_as_terminal", False),
    (False, "done_ignored", True), (True, "done_ignored", True),
])
def test_on_policy_bootstrap_switches(truncate, bug, bootstrapped):
    gamma = 0.5
    with bugs.switched_on(*([bug] if bug else [])):
        returns, _ = _rollout(truncate, gamma)
    last_val = 5.0 if bootstrapped else 0.0
    np.testing.assert_allclose(returns, [1 + gamma + gamma ** 2 + gamma ** 3 * last_val,
                                         1 + gamma + gamma ** 2 * last_val, 1 + gamma * last_val])


def test_observations_float64_reaches_the_policy_only_when_switched_on():
    _, ac = _rollout(truncate=False)
    assert ac.dtypes == {torch.float32}
    with bugs.switched_on("observations_float64"):
        _, ac = _rollout(truncate=False)
    assert ac.dtypes == {torch.float64}
    real = vpg_core.MLPActorCritic(spaces.Box(-1, 1, (3,)), spaces.Discrete(2))
    with pytest.raises(RuntimeError):   # what the learner meets: PyTorch refuses float64 against float32
        real.act(torch.zeros(3, dtype=torch.float64))


@pytest.mark.parametrize("algo", ["vpg", "ppo"])
def test_learning_rate_x100_multiplies_the_policy_learning_rate_only(algo, monkeypatch, tmp_path):
    import importlib

    module = importlib.import_module("spinup_lite.algos.%s.%s" % (algo, algo))
    made = []

    class RecordingAdam(torch.optim.Adam):
        def __init__(self, params, lr):
            made.append(lr)
            super().__init__(params, lr=lr)

    monkeypatch.setattr(module, "Adam", RecordingAdam)
    kwargs = dict(steps_per_epoch=40, epochs=1, train_v_iters=1, pi_lr=1e-3, vf_lr=2e-3)
    if algo == "ppo":
        kwargs["train_pi_iters"] = 1
    train = getattr(module, algo)
    train(lambda: gym.make("CartPole-v1"), logger_kwargs=dict(output_dir=str(tmp_path / "a")), **kwargs)
    with bugs.switched_on("learning_rate_x100"):
        train(lambda: gym.make("CartPole-v1"), logger_kwargs=dict(output_dir=str(tmp_path / "b")), **kwargs)
    assert made == pytest.approx([1e-3, 2e-3, 1e-1, 2e-3])


# --------------------------------------------------------------------------------------------------------
# Off-policy: stored done flags, target networks, Q shapes, log-std
# --------------------------------------------------------------------------------------------------------

class _Episodes(gym.Env):
    """Episodes alternate: 3 steps then terminated, 3 steps then truncated."""

    def __init__(self):
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.episode, self.t = -1, 0

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.episode, self.t = self.episode + 1, 0
        return np.array([self.episode, 0], dtype=np.float32), {}

    def step(self, action):
        self.t += 1
        end, truncating = self.t >= 3, self.episode % 2 == 1
        return (np.array([self.episode, self.t], dtype=np.float32), 1.0, end and not truncating,
                end and truncating, {})


def _stored_done(tmp_path, bug):
    buf = off_policy.ReplayBuffer(2, 1, 100)
    env = _Episodes()   # train_loop's first reset() starts episode 0
    with bugs.switched_on(*([bug] if bug else [])):
        off_policy.train_loop(env, _Episodes(), EpochLogger(output_dir=str(tmp_path / str(bug))), buf,
                              lambda obs, det: np.zeros(1, dtype=np.float32), lambda batch, timer: None,
                              checkpoint_items={}, log_keys={}, steps_per_epoch=12, epochs=1, start_steps=0,
                              update_after=100, batch_size=4, max_ep_len=1000, num_test_episodes=1,
                              update_every=None, save_freq=1)
    return buf.done_buf[:12].tolist()


@pytest.mark.parametrize("bug, expected_ends", [
    (None, [1, 0, 1, 0]),                       # terminated, truncated, terminated, truncated
    ("truncation_as_terminal", [1, 1, 1, 1]),
    ("done_ignored", [0, 0, 0, 0]),
])
def test_off_policy_done_switches_change_only_the_stored_done(tmp_path, bug, expected_ends):
    done = _stored_done(tmp_path, bug)
    assert done[2::3] == expected_ends
    assert [d for i, d in enumerate(done) if i % 3 != 2] == [0] * 8   # steps inside episodes stay 0


def test_target_network_frozen_stops_exactly_the_polyak_update():
    torch.manual_seed(0)
    params, start = [torch.randn(3, 2), torch.randn(4)], [torch.randn(3, 2), torch.randn(4)]
    healthy = [t.clone() for t in start]
    off_policy.polyak_update(params, healthy, 0.9)
    for p, t0, t in zip(params, start, healthy):
        torch.testing.assert_close(t, 0.9 * t0 + 0.1 * p)
    frozen = [t.clone() for t in start]
    with bugs.switched_on("target_network_frozen"):
        off_policy.polyak_update(params, frozen, 0.9)
    assert all(torch.equal(t, t0) for t, t0 in zip(frozen, start))


def _batch(b=5, obs_dim=3, act_dim=2):
    g = torch.Generator().manual_seed(1)
    return dict(obs=torch.randn(b, obs_dim, generator=g), obs2=torch.randn(b, obs_dim, generator=g),
                act=torch.rand(b, act_dim, generator=g) * 2 - 1, rew=torch.randn(b, generator=g),
                done=(torch.rand(b, generator=g) < 0.4).float())


def test_q_not_squeezed_gives_exercise_2_2s_broadcast_loss():
    torch.manual_seed(0)
    box = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
    ac = ddpg_core.MLPActorCritic(spaces.Box(-np.inf, np.inf, (3,), np.float32), box, hidden_sizes=(8,))
    data, gamma = _batch(), 0.9
    q, q_targ = ac.q(data["obs"], data["act"]), ac.q(data["obs2"], ac.pi(data["obs2"]))
    not_done = 1 - data["done"]
    backup = data["rew"] + gamma * not_done * q_targ
    healthy, _ = ddpg_loss_q(ac, ac, data, gamma)
    torch.testing.assert_close(healthy, ((q - backup) ** 2).mean())
    with pytest.raises(UserError, match="\\[5, 1\\]"):   # the guard catches a [B, 1] Q-value...
        off_policy.check_batch_shapes(data, q=q[:, None])
    with bugs.switched_on("q_not_squeezed"):   # ...but the switch turns the guard off, as in exercise 2.2
        off_policy.check_batch_shapes(data, q=q[:, None])
        assert ac.q(data["obs"], data["act"]).shape == (5, 1)
        bugged, _ = ddpg_loss_q(ac, ac, data, gamma)
    # Both Q(s_i, a_i) and Q_targ(s'_i, .) are [B, 1]; r_j and d_j are [B]: the backup itself is [B, B],
    # r_j + gamma (1 - d_j) Q_targ(s'_i), so Q(s_i, a_i) is fitted to the rewards of every transition j.
    bugged_backup = data["rew"][None, :] + gamma * not_done[None, :] * q_targ[:, None]
    torch.testing.assert_close(bugged, ((q[:, None] - bugged_backup) ** 2).mean())
    assert not torch.allclose(bugged, healthy)


def test_log_std_unclamped_lets_the_log_std_past_its_bound():
    actor = sac_core.SquashedGaussianMLPActor(3, 2, (4,), torch.nn.ReLU, np.ones(2))
    with torch.no_grad():   # log-std = 5 for every state, above LOG_STD_MAX = 2; the mean is 0
        for layer in (actor.mu_layer, actor.log_std_layer):
            layer.weight.zero_()
        actor.mu_layer.bias.zero_()
        actor.log_std_layer.bias.fill_(5.0)
    obs = torch.randn(4, 3)

    def expected_logp(log_std):   # deterministic: u = mu = 0, eps = 0, tanh's Jacobian is 1 at 0
        return torch.full((4,), 2 * (-log_std - 0.5 * np.log(2 * np.pi)))

    _, logp = actor(obs, deterministic=True)
    torch.testing.assert_close(logp, expected_logp(sac_core.LOG_STD_MAX))
    with bugs.switched_on("log_std_unclamped"):
        _, logp = actor(obs, deterministic=True)
    torch.testing.assert_close(logp, expected_logp(5.0))
