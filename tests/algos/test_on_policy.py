"""Tests of what VPG, TRPO and PPO share: buffer, networks, rollout loop, logging, saving, resuming, parallel.

The runs here are tiny (a few hundred CartPole steps): they check behaviour, not learning. Learning tests
are in test_vpg.py, test_trpo.py and test_ppo.py.
"""
import csv
import os
import subprocess
import sys
import textwrap

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces

import spinup_lite
from spinup_lite.algos import on_policy
from spinup_lite.algos.vpg import core
from spinup_lite.utils.errors import UserError
from spinup_lite.utils.logx import EpochLogger, load_actor_critic

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


@pytest.fixture(autouse=True)
def one_thread():
    """The machine is small and shared: keep torch to one thread, and restore the setting afterwards."""
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)


def read_progress(run_dir):
    with open(os.path.join(run_dir, "progress.txt")) as f:
        return list(csv.DictReader(f, delimiter="\t"))


def tiny_kwargs(algo):
    """Small but complete runs: a few hundred steps per epoch, a few update iterations."""
    kwargs = dict(steps_per_epoch=300, max_ep_len=200, train_v_iters=3)
    if algo == "ppo":
        kwargs["train_pi_iters"] = 3
    if algo == "trpo":
        kwargs["cg_iters"] = 3
    return kwargs


def cartpole():
    return gym.make("CartPole-v1")


# --------------------------------------------------------------------------------------------------------
# discount_cumsum and GAEBuffer against hand computations
# --------------------------------------------------------------------------------------------------------

def test_discount_cumsum_by_hand():
    np.testing.assert_allclose(on_policy.discount_cumsum(np.array([1.0, 2.0, 3.0]), 0.5),
                               [1 + 0.5 * 2 + 0.25 * 3, 2 + 0.5 * 3, 3])
    np.testing.assert_allclose(on_policy.discount_cumsum(np.array([1.0, 1.0]), 0.0), [1.0, 1.0])


def test_discount_cumsum_of_integers_is_float():
    """Integer rewards (a list or an int array) give the exact fractions, not numbers rounded down."""
    for rewards in ([1, 1, 1], np.array([1, 1, 1], dtype=np.int64)):
        out = on_policy.discount_cumsum(rewards, 0.5)
        assert out.dtype == np.float64
        np.testing.assert_array_equal(out, [1.75, 1.5, 1.0])  # the example of the docstring
    # Float inputs keep their precision: the float32 buffers stay float32.
    assert on_policy.discount_cumsum(np.ones(3, dtype=np.float32), 0.5).dtype == np.float32


def fill_path(buf, rewards):
    for t, r in enumerate(rewards):
        buf.store(np.full(2, t, dtype=np.float32), np.zeros(1), r)


def test_gae_terminated_path_by_hand():
    gamma, lam = 0.9, 0.8
    buf = on_policy.GAEBuffer((2,), (1,), 3, gamma, lam)
    rewards, values = [1.0, 2.0, 3.0], np.array([0.5, 1.0, 1.5], dtype=np.float32)
    fill_path(buf, rewards)
    buf.finish_path(values, np.zeros(3), last_val=0.0)  # terminated: nothing after the last state

    # By hand: deltas, then advantages and rewards-to-go as explicit sums.
    d0 = 1 + gamma * 1.0 - 0.5
    d1 = 2 + gamma * 1.5 - 1.0
    d2 = 3 + gamma * 0.0 - 1.5
    gl = gamma * lam
    np.testing.assert_allclose(buf.adv_buf, [d0 + gl * d1 + gl ** 2 * d2, d1 + gl * d2, d2], rtol=1e-6)
    np.testing.assert_allclose(buf.ret_buf, [1 + gamma * 2 + gamma ** 2 * 3, 2 + gamma * 3, 3], rtol=1e-6)


def test_gae_truncated_path_bootstraps_from_last_value():
    gamma, lam, last_val = 0.9, 0.8, 10.0
    buf = on_policy.GAEBuffer((2,), (1,), 2, gamma, lam)
    fill_path(buf, [1.0, 2.0])
    buf.finish_path(np.array([0.5, 1.0]), np.zeros(2), last_val=last_val)

    d0 = 1 + gamma * 1.0 - 0.5
    d1 = 2 + gamma * last_val - 1.0
    np.testing.assert_allclose(buf.adv_buf, [d0 + gamma * lam * d1, d1], rtol=1e-6)
    np.testing.assert_allclose(buf.ret_buf, [1 + gamma * 2 + gamma ** 2 * last_val, 2 + gamma * last_val],
                               rtol=1e-6)


def test_paths_are_independent_and_get_normalizes():
    buf = on_policy.GAEBuffer((2,), (1,), 5, gamma=0.99, lam=0.95)
    fill_path(buf, [1.0, 1.0, 1.0])
    buf.finish_path(np.zeros(3), np.full(3, -0.5), last_val=0.0)
    fill_path(buf, [5.0, 5.0])
    buf.finish_path(np.zeros(2), np.full(2, -0.7), last_val=0.0)
    # The second path's returns do not leak into the first one's.
    assert buf.ret_buf[2] == pytest.approx(1.0)
    assert buf.ret_buf[4] == pytest.approx(5.0)

    data = buf.get()
    assert data["obs"].shape == (5, 2) and data["act"].shape == (5, 1)
    for key in ("ret", "adv", "logp"):
        assert data[key].shape == (5,) and data[key].dtype == torch.float32
    assert data["adv"].mean().item() == pytest.approx(0.0, abs=1e-6)
    assert data["adv"].std(unbiased=False).item() == pytest.approx(1.0, abs=1e-4)
    np.testing.assert_allclose(data["logp"].numpy(), [-0.5, -0.5, -0.5, -0.7, -0.7], rtol=1e-6)
    assert buf.ptr == 0  # emptied, ready for the next epoch


def test_get_requires_full_buffer_and_closed_path():
    buf = on_policy.GAEBuffer((2,), (1,), 2)
    fill_path(buf, [1.0])
    with pytest.raises(AssertionError):
        buf.get()
    fill_path(buf, [1.0])
    with pytest.raises(AssertionError):
        buf.get()  # full, but the path was never finished


# --------------------------------------------------------------------------------------------------------
# Networks
# --------------------------------------------------------------------------------------------------------

def test_mlp_matches_layer_by_layer_computation():
    torch.manual_seed(0)
    net = core.MLP([3, 5, 4, 2], torch.nn.Tanh)
    x = torch.randn(7, 3)
    expected = x
    for i, layer in enumerate(net.layers):
        expected = layer(expected)
        if i < len(net.layers) - 1:
            expected = torch.tanh(expected)
    torch.testing.assert_close(net(x), expected)


@pytest.mark.parametrize("action_space, act_shape", [
    (spaces.Discrete(3), ()),
    (spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32), (2,)),
])
def test_actor_shapes_and_deterministic_act(action_space, act_shape):
    torch.manual_seed(0)
    obs_space = spaces.Box(-np.inf, np.inf, shape=(4,), dtype=np.float32)
    ac = core.MLPActorCritic(obs_space, action_space, hidden_sizes=(8,))
    obs = torch.randn(6, 4)

    actions = torch.as_tensor(ac.act(obs))
    assert tuple(actions.shape) == (6,) + act_shape
    pi, logp = ac.pi(obs, actions.float())
    assert logp.shape == (6,)
    assert pi.entropy().shape == (6,)
    assert ac.v(obs).shape == (6,)
    # log_prob agrees with the density written out by hand.
    if isinstance(action_space, spaces.Discrete):
        logits = ac.pi.logits_net(obs)
        expected = torch.log_softmax(logits, -1).gather(1, actions.long().unsqueeze(1)).squeeze(1)
    else:
        mu, std = ac.pi.mu_net(obs), torch.exp(ac.pi.log_std)
        expected = (-0.5 * ((actions - mu) / std) ** 2 - torch.log(std) - 0.5 * np.log(2 * np.pi)).sum(-1)
    torch.testing.assert_close(logp, expected)

    a, v, logp_a = ac.step(obs[0])
    assert np.shape(a) == act_shape and np.shape(v) == () and np.shape(logp_a) == ()

    # Deterministic: the mode, the same every time.
    mode = ac.act(obs, deterministic=True)
    np.testing.assert_array_equal(mode, ac.act(obs, deterministic=True))
    if isinstance(action_space, spaces.Discrete):
        np.testing.assert_array_equal(mode, ac.pi.logits_net(obs).argmax(-1).numpy())
    else:
        np.testing.assert_allclose(mode, ac.pi.mu_net(obs).detach().numpy())
        assert ac.pi.log_std.detach().numpy() == pytest.approx([-0.5, -0.5])


BOX_OBS = spaces.Box(-np.inf, np.inf, shape=(5,), dtype=np.float32)
BOX_ACT = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)


@pytest.mark.parametrize("activation", [torch.nn.Tanh, torch.nn.ReLU])
def test_the_numpy_sampler_draws_what_act_draws_from_the_same_random_numbers(activation):
    torch.manual_seed(0)
    ac = core.MLPActorCritic(BOX_OBS, BOX_ACT, hidden_sizes=(16, 16), activation=activation)
    sampler = ac.rollout_sampler()
    observations = torch.randn(50, 5)
    torch.manual_seed(1)
    by_torch = np.stack([ac.act(obs) for obs in observations])
    state_after_torch = torch.get_rng_state()
    torch.manual_seed(1)
    by_numpy = np.stack([sampler(obs.numpy()) for obs in observations])
    assert by_numpy.dtype == by_torch.dtype == np.float32 and by_numpy.shape == (50, 3)
    # The same draws (numpy's sums may round their last bit differently) and the same generator state after.
    np.testing.assert_allclose(by_numpy, by_torch, rtol=1e-5, atol=1e-6)
    assert torch.equal(torch.get_rng_state(), state_after_torch)
    # The weights are read through views: an in-place update (what the optimizers do) is seen at once.
    with torch.no_grad():
        ac.pi.mu_net.layers[-1].bias.add_(10.0)
    torch.manual_seed(2)
    shifted = sampler(observations[0].numpy())
    torch.manual_seed(2)
    np.testing.assert_allclose(shifted, ac.act(observations[0]), rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("n_actions, activation", [(2, torch.nn.Tanh), (5, torch.nn.ReLU)])
def test_the_categorical_numpy_sampler_draws_what_act_draws_from_the_same_random_numbers(n_actions, activation):
    torch.manual_seed(0)
    ac = core.MLPActorCritic(BOX_OBS, spaces.Discrete(n_actions), hidden_sizes=(16, 16), activation=activation)
    sampler = ac.rollout_sampler()
    observations = torch.randn(2000, 5) * 3   # spread out, so that some actions are nearly certain
    torch.manual_seed(1)
    by_torch = np.array([ac.act(obs) for obs in observations])
    state_after_torch = torch.get_rng_state()
    torch.manual_seed(1)
    by_numpy = np.array([sampler(obs.numpy()) for obs in observations])
    assert by_numpy.dtype == by_torch.dtype == np.int64
    assert set(by_torch) == set(range(n_actions))   # every action drawn: the comparison below means something
    np.testing.assert_array_equal(by_numpy, by_torch)
    assert torch.equal(torch.get_rng_state(), state_after_torch)
    # Views of the weights: a large enough change of the last bias makes action 0 (nearly) certain at once.
    with torch.no_grad():
        ac.pi.logits_net.layers[-1].bias[0] += 100.0
    assert {int(sampler(obs.numpy())) for obs in observations[:20]} == {0}


def test_the_rollout_sampler_is_declined_where_it_would_not_compute_act():
    class OwnAct(core.MLPActorCritic):
        def act(self, obs, deterministic=False):
            return super().act(obs, deterministic)

    class OwnSample(core.MLPGaussianActor):
        def sample(self, obs):
            return super().sample(obs) * 2

    class OwnCategoricalSample(core.MLPCategoricalActor):
        def sample(self, obs):
            return 1 - super().sample(obs)

    assert core.MLPActorCritic(BOX_OBS, BOX_ACT, activation=torch.nn.ELU).rollout_sampler() is None
    assert core.MLPActorCritic(BOX_OBS, spaces.Discrete(2), activation=torch.nn.ELU).rollout_sampler() is None
    categorical = core.MLPActorCritic(BOX_OBS, spaces.Discrete(2))
    assert categorical.rollout_sampler() is not None
    categorical.pi = OwnCategoricalSample(5, 2, (8,), torch.nn.Tanh)
    assert categorical.rollout_sampler() is None
    assert OwnAct(BOX_OBS, BOX_ACT).rollout_sampler() is None
    ac = core.MLPActorCritic(BOX_OBS, BOX_ACT)
    ac.pi = OwnSample(5, 3, (8,), torch.nn.Tanh)
    assert ac.rollout_sampler() is None


@pytest.mark.parametrize("env_id, obs_dim", [("Pendulum-v1", 3), ("CartPole-v1", 4)])
def test_a_one_environment_rollout_samples_with_numpy_and_several_environments_with_act(env_id, obs_dim):
    acted_on = []

    def one_rollout(num_envs):
        envs = [gym.make(env_id) for _ in range(num_envs)]
        for i, env in enumerate(envs):
            env.reset(seed=i)
        ac = core.MLPActorCritic(envs[0].observation_space, envs[0].action_space, hidden_sizes=(8,))
        real_act = ac.act
        ac.act = lambda obs, deterministic=False: acted_on.append(tuple(obs.shape)) or real_act(obs, deterministic)
        buf = on_policy.make_buffer(envs[0], 20 * num_envs, 0.99, 0.97, num_envs=num_envs)
        logger = EpochLogger.__new__(EpochLogger)
        logger.epoch_dict = {}
        on_policy.collect_epoch(envs if num_envs > 1 else envs[0], ac, buf, logger, max_ep_len=1000)
        return buf

    buf = one_rollout(1)
    assert acted_on == []          # one environment: the numpy sampler, never act()
    assert np.isfinite(buf.act_buf).all() and np.abs(buf.act_buf).max() > 0
    one_rollout(2)
    assert acted_on == [(2, obs_dim)] * 20


def test_gaussian_sampling_has_the_policy_std():
    torch.manual_seed(0)
    obs_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
    ac = core.MLPActorCritic(obs_space, spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32))
    samples = ac.act(torch.zeros(20000, 1))
    mean = ac.act(torch.zeros(1), deterministic=True)
    assert samples.mean() == pytest.approx(float(mean[0]), abs=0.02)
    assert samples.std() == pytest.approx(np.exp(-0.5), rel=0.03)


@pytest.mark.parametrize("obs_space, action_space, word", [
    (spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32), spaces.MultiBinary(4), "MultiBinary"),
    (spaces.Dict({"x": spaces.Box(-1.0, 1.0, shape=(3,))}), spaces.Discrete(2), "Dict"),
    (spaces.Box(0, 255, shape=(8, 8, 3), dtype=np.uint8), spaces.Discrete(2), "FlattenObservation"),
    (spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32), spaces.Discrete(3, start=1), "numbers discrete"),
])
def test_unsupported_spaces_raise_user_error(obs_space, action_space, word):
    with pytest.raises(UserError, match=word):
        core.MLPActorCritic(obs_space, action_space)


def test_unsupported_env_fails_before_training(tmp_path):
    def env_fn():
        return gym.make("Blackjack-v1")  # Tuple observation space
    with pytest.raises(UserError, match="flat Box observation space"):
        spinup_lite.ppo(env_fn, epochs=1, steps_per_epoch=100, logger_kwargs=dict(output_dir=str(tmp_path)))


# --------------------------------------------------------------------------------------------------------
# The rollout loop
# --------------------------------------------------------------------------------------------------------

class _CountingEnv(gym.Env):
    """Observation = step count within the episode; reward 1 per step; terminates after ``term_at`` steps.

    With a TimeLimit wrapper of ``limit`` steps (``limit < term_at``), episodes are truncated instead.
    """

    def __init__(self, term_at):
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(1,), dtype=np.float32)
        self.action_space = spaces.Discrete(2)
        self.term_at = term_at
        self.t = 0

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.array([0.0], dtype=np.float32), {}

    def step(self, action):
        self.t += 1
        return np.array([self.t], dtype=np.float32), 1.0, self.t >= self.term_at, False, {}


class _Five(torch.nn.Module):
    def forward(self, obs):
        return torch.full(obs.shape[:-1], 5.0)


class _ConstantValue(core.MLPActorCritic):
    """The default actor-critic, with its value function replaced by the constant 5."""

    def __init__(self, observation_space, action_space):
        super().__init__(observation_space, action_space, hidden_sizes=(4,))
        self.v = _Five()


def _collect(env, steps, max_ep_len, gamma=0.5):
    env.reset(seed=0)
    ac = _ConstantValue(env.observation_space, env.action_space)
    buf = on_policy.GAEBuffer(env.observation_space.shape, env.action_space.shape, steps, gamma, lam=1.0)
    logger = EpochLogger.__new__(EpochLogger)  # only store() is needed: no files
    logger.epoch_dict = {}
    on_policy.collect_epoch(env, ac, buf, logger, max_ep_len)
    return buf, logger.epoch_dict


def test_rollout_terminal_vs_truncated_bootstrap():
    gamma = 0.5
    # Terminated after 3 steps: the last reward-to-go is just the reward (no bootstrap).
    buf, stored = _collect(_CountingEnv(term_at=3), steps=6, max_ep_len=100, gamma=gamma)
    np.testing.assert_allclose(buf.ret_buf[:3], [1 + gamma + gamma ** 2, 1 + gamma, 1.0])
    np.testing.assert_allclose(buf.obs_buf[:4, 0], [0, 1, 2, 0])  # reset after the terminal step
    assert stored["EpRet"] == [3.0, 3.0] and stored["EpLen"] == [3, 3]

    # Truncated by a TimeLimit after 2 steps: bootstrap with V = 5.
    env = gym.wrappers.TimeLimit(_CountingEnv(term_at=100), max_episode_steps=2)
    buf, stored = _collect(env, steps=4, max_ep_len=100, gamma=gamma)
    np.testing.assert_allclose(buf.ret_buf[:2], [1 + gamma * 1 + gamma ** 2 * 5, 1 + gamma * 5])
    assert stored["EpLen"] == [2, 2]

    # Cut by max_ep_len: the same bootstrap.
    buf, stored = _collect(_CountingEnv(term_at=100), steps=4, max_ep_len=2, gamma=gamma)
    np.testing.assert_allclose(buf.ret_buf[:2], [1 + gamma * 1 + gamma ** 2 * 5, 1 + gamma * 5])


def test_rollout_epoch_cut_is_bootstrapped_but_not_logged():
    gamma = 0.5
    buf, stored = _collect(_CountingEnv(term_at=4), steps=6, max_ep_len=100, gamma=gamma)
    # One full episode (4 steps) is logged; the 2-step rest cut by the epoch end is not.
    assert stored["EpRet"] == [4.0] and stored["EpLen"] == [4]
    np.testing.assert_allclose(buf.ret_buf[4:], [1 + gamma * 1 + gamma ** 2 * 5, 1 + gamma * 5])
    assert np.concatenate(stored["VVals"]).shape == (6,)


def test_rollout_clips_only_what_the_env_sees():
    seen = []

    class Recorder(gym.Wrapper):
        def step(self, action):
            seen.append(np.array(action))
            return super().step(action)

    env = Recorder(gym.make("Pendulum-v1"))
    env.reset(seed=0)
    torch.manual_seed(0)
    ac = core.MLPActorCritic(env.observation_space, env.action_space)
    with torch.no_grad():
        ac.pi.log_std.fill_(2.0)  # std ~ 7: many samples fall outside [-2, 2]
    buf = on_policy.make_buffer(env, 200, 0.99, 0.97)
    logger = EpochLogger.__new__(EpochLogger)
    logger.epoch_dict = {}
    on_policy.collect_epoch(env, ac, buf, logger, max_ep_len=1000)
    seen = np.array(seen)
    assert np.all(np.abs(seen) <= 2.0)
    assert np.any(np.abs(buf.act_buf) > 2.0)  # the buffer keeps the raw samples
    np.testing.assert_allclose(np.clip(buf.act_buf, -2, 2), seen, rtol=1e-6)


def _collect_envs(envs, steps, max_ep_len, gamma=0.5, lam=1.0):
    """collect_epoch over several environments, with V = 5 everywhere; returns the buffer and the logger's dict."""
    for i, env in enumerate(envs):
        env.reset(seed=i)
    ac = _ConstantValue(envs[0].observation_space, envs[0].action_space)
    buf = on_policy.GAEBuffer(envs[0].observation_space.shape, envs[0].action_space.shape, steps, gamma, lam,
                              num_envs=len(envs))
    logger = EpochLogger.__new__(EpochLogger)
    logger.epoch_dict = {}
    on_policy.collect_epoch(envs, ac, buf, logger, max_ep_len)
    return buf, logger.epoch_dict


def test_two_env_rollout_gae_per_environment_by_hand():
    # Environment 0 terminates after 3 steps, then starts again and is cut by the epoch end after 1 step;
    # environment 1 is truncated by a time limit every 2 steps. 4 steps each, gamma = lam = 0.5, V = 5.
    gamma, lam = 0.5, 0.5
    envs = [_CountingEnv(term_at=3), gym.wrappers.TimeLimit(_CountingEnv(term_at=100), max_episode_steps=2)]
    buf, stored = _collect_envs(envs, steps=8, max_ep_len=100, gamma=gamma, lam=lam)
    # The rows are in time order, both environments' steps of time t together: reshaped [t, env] and
    # transposed, row 0 is environment 0's epoch, row 1 environment 1's. Each starts from a reset state (0)
    # and no reset step is stored: a reset observation is the first of the next trajectory.
    def per_env(flat):
        return flat.reshape(4, 2).T

    np.testing.assert_allclose(per_env(buf.obs_buf[:, 0]), [[0, 1, 2, 0], [0, 1, 0, 1]])
    # Rewards-to-go. Env 0: terminated (no bootstrap), then 1 + gamma * V. Env 1: bootstrapped with V = 5
    # at each time limit, never with the other environment's values.
    np.testing.assert_allclose(per_env(buf.ret_buf), [[1 + gamma + gamma ** 2, 1 + gamma, 1.0, 1 + gamma * 5],
                                                      [1 + gamma + gamma ** 2 * 5, 1 + gamma * 5,
                                                       1 + gamma + gamma ** 2 * 5, 1 + gamma * 5]])
    # GAE: delta = r + gamma * V' - V is 1 + 2.5 - 5 = -1.5 with a bootstrap or a next state, 1 - 5 = -4 at
    # the terminal step; A_t = delta_t + gamma * lam * A_{t+1} within each trajectory only.
    np.testing.assert_allclose(per_env(buf.adv_buf), [[-1.5 + 0.25 * (-1.5 + 0.25 * -4), -1.5 + 0.25 * -4, -4, -1.5],
                                                      [-1.5 + 0.25 * -1.5, -1.5, -1.5 + 0.25 * -1.5, -1.5]])
    # Finished episodes in the order they ended (env 1 at step 2, env 0 at step 3, env 1 at step 4);
    # env 0's last, cut one is not logged.
    assert stored["EpRet"] == [2.0, 3.0, 2.0] and stored["EpLen"] == [2, 3, 2]
    assert np.concatenate(stored["VVals"]).shape == (8,)


def test_rollout_evaluates_the_policy_once_per_step_for_all_environments():
    calls = []

    class Counting(core.MLPActorCritic):
        def act(self, obs, deterministic=False):
            calls.append(tuple(obs.shape))
            return super().act(obs, deterministic)

    envs = [gym.make("CartPole-v1") for _ in range(4)]
    for i, env in enumerate(envs):
        env.reset(seed=i)
    ac = Counting(envs[0].observation_space, envs[0].action_space, hidden_sizes=(8,))
    buf = on_policy.make_buffer(envs[0], 40, 0.99, 0.97, num_envs=4)
    logger = EpochLogger.__new__(EpochLogger)
    logger.epoch_dict = {}
    on_policy.collect_epoch(envs, ac, buf, logger, max_ep_len=1000)
    assert calls == [(4, 4)] * 10  # 40 steps = 10 batched calls on [num_envs, obs_dim]
    buf.get()  # filled exactly


def test_num_envs_must_divide_the_epoch(tmp_path):
    from spinup_lite.utils import checks

    out = tmp_path / "run"
    with pytest.raises(UserError, match="ppo: steps_per_epoch=301 gives each of the 1 process.*num_envs=2"):
        spinup_lite.ppo(cartpole, steps_per_epoch=301, num_envs=2, logger_kwargs=dict(output_dir=str(out)))
    assert not out.exists()  # refused before the run folder was made
    # The launcher says the same before it starts 2 processes: 600 / 2 = 300 steps each, not a multiple of 8.
    with pytest.raises(UserError, match="gives each of the 2 process\\(es\\) 300 steps.*divisible by 16"):
        checks.check_training_call(spinup_lite.vpg, dict(steps_per_epoch=600, num_envs=8), num_cpu=2)


@pytest.mark.parametrize("name", ["cartpole", "pendulum"])
def test_default_rows_equal_the_code_before_num_envs(name, tmp_path):
    """One environment and full batches give the rows of the code before num_envs.

    On the machine that made the committed rows they are equal as text, to the last digit. Another CPU or
    build may round a matrix product's last bit differently, so the comparison is: the same columns, the
    same counts (epochs, steps, episode lengths and returns, which are integers here or means of integers)
    and every float within rtol 1e-5 / atol 1e-6 (LossPi of normalised advantages is ~1e-8 by construction;
    a Delta column within 1e-5 of the loss it is a difference of). The one-environment rollout now draws
    its Gaussian actions with numpy (MLPGaussianActor.numpy_sampler), whose matrix-vector products round
    differently from PyTorch's: that moves the Pendulum rows by such last bits, and nothing else.
    A change of semantics (another bootstrap, another order of updates, a lost step) moves the values by far
    more than that."""
    sys.path.insert(0, os.path.join(REPO_ROOT, "scripts"))
    try:
        import on_policy_reference_rows as reference
    finally:
        sys.path.pop(0)
    rows = reference.ppo_run(reference.RUNS[name], str(tmp_path))
    with open(os.path.join(REPO_ROOT, "tests", "algos", "reference_rows", "ppo_%s.tsv" % name)) as f:
        expected = list(csv.reader(f, delimiter="\t"))
    assert rows[0] == expected[0] and len(rows) == len(expected)
    got, want = np.array(rows[1:], dtype=float), np.array(expected[1:], dtype=float)
    # DeltaLossV is LossV after the update minus LossV before it: the rounding of two float32 losses of
    # ~1e5 shows in it at ~1e-5 of LossV (not of the delta), so that is its tolerance.
    header = expected[0]
    atol = np.full(len(header), 1e-6)
    for i, name in enumerate(header):
        if name.startswith("Delta") and name[len("Delta"):] in header:
            atol[i] = 1e-5 * np.abs(want[:, header.index(name[len("Delta"):])]).max()
    assert np.allclose(got, want, rtol=1e-5, atol=atol), \
        f"rows differ from the code before num_envs:\n{rows}\nexpected\n{expected}"


def test_resume_with_two_envs_gives_the_same_run(tmp_path):
    kwargs = dict(tiny_kwargs("ppo"), num_envs=2)
    straight, split = str(tmp_path / "straight"), str(tmp_path / "split")
    spinup_lite.ppo(cartpole, epochs=3, logger_kwargs=dict(output_dir=straight), **kwargs)
    spinup_lite.ppo(cartpole, epochs=1, logger_kwargs=dict(output_dir=split), **kwargs)
    spinup_lite.ppo(cartpole, epochs=3, logger_kwargs=dict(output_dir=split, resume=True), **kwargs)
    expected = _rows_without_time(straight)
    assert len(expected) == 3
    assert _rows_without_time(split) == expected


def test_gradient_batches_full_batch_and_minibatches():
    data = dict(obs=torch.arange(10.0).reshape(10, 1), adv=torch.arange(10.0))
    full = list(on_policy.gradient_batches(data, None, None, 3))
    assert len(full) == 3 and all(batch is data for batch in full)
    torch.manual_seed(0)
    mini = list(on_policy.gradient_batches(data, 4, 2, full_batch_steps=99))
    assert [len(batch["adv"]) for batch in mini] == [4, 4, 2, 4, 4, 2]  # 2 passes of 10 samples
    for one_pass in (mini[:3], mini[3:]):  # each pass sees every sample once, rows kept together
        assert sorted(torch.cat([b["adv"] for b in one_pass]).tolist()) == list(range(10))
        for batch in one_pass:
            assert torch.equal(batch["obs"][:, 0], batch["adv"])


# --------------------------------------------------------------------------------------------------------
# Whole (tiny) runs: logged columns, saving, resume, crash, two processes
# --------------------------------------------------------------------------------------------------------

COMMON_COLUMNS = ["Epoch", "AverageEpRet", "StdEpRet", "MaxEpRet", "MinEpRet", "EpLen", "AverageVVals",
                  "StdVVals", "MaxVVals", "MinVVals", "TotalEnvInteracts", "LossPi", "LossV", "DeltaLossPi",
                  "DeltaLossV", "Entropy", "KL"]
EXTRA_COLUMNS = dict(vpg=[], ppo=["ClipFrac", "StopIter"], trpo=["BacktrackIters"])


@pytest.mark.parametrize("algo", ["vpg", "trpo", "ppo"])
def test_columns_files_and_save_load_round_trip(algo, tmp_path):
    run_dir = str(tmp_path / algo)
    ac = getattr(spinup_lite, algo)(cartpole, epochs=2, logger_kwargs=dict(output_dir=run_dir),
                                    **tiny_kwargs(algo))
    with open(os.path.join(run_dir, "progress.txt")) as f:
        header = f.readline().rstrip("\n").split("\t")
    assert header == COMMON_COLUMNS + EXTRA_COLUMNS[algo] + ["Time"]
    rows = read_progress(run_dir)
    assert [int(r["Epoch"]) for r in rows] == [0, 1]
    assert [int(float(r["TotalEnvInteracts"])) for r in rows] == [300, 600]
    for name in ("config.json", "env.json", "pyt_save/model.pt", "pyt_save/model_info.json",
                 "pyt_save/checkpoint.pt"):
        assert os.path.exists(os.path.join(run_dir, name)), name

    loaded = load_actor_critic(run_dir)
    obs = torch.randn(50, 4)
    np.testing.assert_array_equal(loaded.act(obs, deterministic=True), ac.act(obs, deterministic=True))
    torch.testing.assert_close(loaded.v(obs), ac.v(obs))


def _rows_without_time(run_dir):
    return [{k: v for k, v in row.items() if k != "Time"} for row in read_progress(run_dir)]


@pytest.mark.parametrize("algo", ["vpg", "trpo", "ppo"])
def test_resume_gives_the_same_run(algo, tmp_path):
    train = getattr(spinup_lite, algo)
    straight, split = str(tmp_path / "straight"), str(tmp_path / "split")
    train(cartpole, epochs=4, logger_kwargs=dict(output_dir=straight), **tiny_kwargs(algo))
    train(cartpole, epochs=2, logger_kwargs=dict(output_dir=split), **tiny_kwargs(algo))
    train(cartpole, epochs=4, logger_kwargs=dict(output_dir=split, resume=True), **tiny_kwargs(algo))

    expected = _rows_without_time(straight)
    assert len(expected) == 4
    assert _rows_without_time(split) == expected
    times = [float(r["Time"]) for r in read_progress(split)]
    assert times == sorted(times)  # Time continues from the saved elapsed time instead of restarting


class _CrashingCartPole(gym.Wrapper):
    """CartPole that raises after ``crash_after`` steps (counted over its lifetime)."""

    def __init__(self, crash_after):
        super().__init__(gym.make("CartPole-v1"))
        self.steps, self.crash_after = 0, crash_after

    def step(self, action):
        self.steps += 1
        if self.steps > self.crash_after:
            raise RuntimeError("simulated crash")
        return super().step(action)


def test_crash_mid_epoch_then_resume(tmp_path):
    run_dir = str(tmp_path / "run")
    kwargs = tiny_kwargs("ppo")
    with pytest.raises(RuntimeError, match="simulated crash"):
        spinup_lite.ppo(lambda: _CrashingCartPole(crash_after=2 * 300 + 150), epochs=4,
                        logger_kwargs=dict(output_dir=run_dir), **kwargs)
    assert [int(r["Epoch"]) for r in read_progress(run_dir)] == [0, 1]
    ckpt = torch.load(os.path.join(run_dir, "pyt_save", "checkpoint.pt"), weights_only=True)
    assert ckpt["epoch"] == 1
    load_actor_critic(run_dir)  # the saved model loads

    spinup_lite.ppo(cartpole, epochs=4, logger_kwargs=dict(output_dir=run_dir, resume=True), **kwargs)
    assert [int(r["Epoch"]) for r in read_progress(run_dir)] == [0, 1, 2, 3]

    # The crash lost nothing: the resumed run is the run that never crashed.
    straight = str(tmp_path / "straight")
    spinup_lite.ppo(cartpole, epochs=4, logger_kwargs=dict(output_dir=straight), **kwargs)
    assert _rows_without_time(run_dir) == _rows_without_time(straight)


TWO_PROCESS_SCRIPT = textwrap.dedent("""
    import sys
    import gymnasium as gym
    import numpy as np
    import torch
    from spinup_lite.utils import parallel

    parallel.fork(2)
    import spinup_lite

    algo, out = sys.argv[1], sys.argv[2]
    extra = dict(train_pi_iters=5) if algo == "ppo" else dict(cg_iters=5)
    ac = getattr(spinup_lite, algo)(lambda: gym.make("CartPole-v1"), steps_per_epoch=400, epochs=2,
                                    train_v_iters=5, logger_kwargs=dict(output_dir=out), **extra)
    params = torch.cat([p.detach().reshape(-1) for p in ac.parameters()]).numpy()
    np.save("%s/params_rank%d.npy" % (out, parallel.proc_id()), params)
""")


@pytest.mark.parametrize("algo", ["ppo", "trpo"])
def test_two_process_run(algo, tmp_path):
    script = tmp_path / "two_procs.py"
    script.write_text(TWO_PROCESS_SCRIPT)
    run_dir = tmp_path / "run"
    env = dict(os.environ, PYTHONPATH=REPO_ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env.pop("WORLD_SIZE", None)
    result = subprocess.run([sys.executable, str(script), algo, str(run_dir)], env=env, capture_output=True,
                            text=True, timeout=240)
    assert result.returncode == 0, result.stderr[-3000:]

    rows = read_progress(str(run_dir))
    assert [int(float(r["TotalEnvInteracts"])) for r in rows] == [400, 800]
    rank0, rank1 = np.load(run_dir / "params_rank0.npy"), np.load(run_dir / "params_rank1.npy")
    # Averaged gradients (PPO) and averaged gradient and Fisher-vector products (TRPO) keep the copies
    # identical.
    np.testing.assert_array_equal(rank0, rank1)
    # ...and they did train: the parameters moved away from a fresh network with the same seed.
    torch.manual_seed(0)
    fresh = core.MLPActorCritic(gym.make("CartPole-v1").observation_space, gym.make("CartPole-v1").action_space)
    assert not np.allclose(rank0, torch.cat([p.detach().reshape(-1) for p in fresh.parameters()]).numpy())
