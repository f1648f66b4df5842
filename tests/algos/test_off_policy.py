"""Tests of what DDPG, TD3 and SAC share: the replay buffer, the update schedule, the loop's bookkeeping,
input checks, saving and resuming."""
import importlib
import io
import os.path as osp

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces

import spinup_lite
from spinup_lite.algos import off_policy
from spinup_lite.utils import logx, parallel
from spinup_lite.utils.errors import UserError
from spinup_lite.utils.logx import EpochLogger

# The off-policy algorithms with continuous actions (DQN, the fourth, has its own tests in test_dqn.py).
ACTOR_CRITIC = ("ddpg", "td3", "sac")

torch.set_num_threads(1)


# ----------------------------------------------------------------------------------------------------------
# ReplayBuffer
# ----------------------------------------------------------------------------------------------------------

def fill(buf, n, start=0):
    """Store transitions numbered start..start+n-1; every field encodes the number i."""
    for i in range(start, start + n):
        buf.store(obs=[i, i], act=[-i], rew=i, next_obs=[i + 1, i + 1], done=i % 2 == 0)


def test_replay_buffer_wraps_around_at_capacity():
    buf = off_policy.ReplayBuffer(obs_dim=2, act_dim=1, size=3)
    fill(buf, 5)
    assert buf.size == 3 and buf.ptr == 2
    # Slots 0 and 1 were overwritten by transitions 3 and 4; slot 2 still holds transition 2.
    np.testing.assert_array_equal(buf.rew_buf, [3, 4, 2])
    np.testing.assert_array_equal(buf.obs_buf[:, 0], [3, 4, 2])
    np.testing.assert_array_equal(buf.obs2_buf[:, 0], [4, 5, 3])
    np.testing.assert_array_equal(buf.act_buf[:, 0], [-3, -4, -2])
    np.testing.assert_array_equal(buf.done_buf, [0, 1, 1])


def test_sample_batch_shapes_dtypes_and_contents():
    buf = off_policy.ReplayBuffer(obs_dim=2, act_dim=1, size=100)
    fill(buf, 10)
    np.random.seed(0)
    batch = buf.sample_batch(64)
    expected_shapes = dict(obs=(64, 2), obs2=(64, 2), act=(64, 1), rew=(64,), done=(64,))
    for key, shape in expected_shapes.items():
        assert isinstance(batch[key], torch.Tensor) and batch[key].dtype == torch.float32
        assert tuple(batch[key].shape) == shape, key
    i = batch["rew"]
    # Only filled slots are sampled, and the fields of one row belong to the same transition.
    assert i.min() >= 0 and i.max() <= 9
    torch.testing.assert_close(batch["obs"][:, 1], i)
    torch.testing.assert_close(batch["obs2"][:, 0], i + 1)
    torch.testing.assert_close(batch["act"][:, 0], -i)
    torch.testing.assert_close(batch["done"], (i % 2 == 0).float())
    # The batch is a copy: changing it must not change the buffer.
    batch["obs"].zero_()
    assert buf.obs_buf[:10, 1].tolist() == list(range(10))


def test_replay_buffer_state_dict_round_trip_through_a_checkpoint_file(tmp_path):
    buf = off_policy.ReplayBuffer(obs_dim=2, act_dim=1, size=1000)
    fill(buf, 7)
    path = str(tmp_path / "buf.pt")
    torch.save(logx._to_torch(buf.state_dict()), path)     # how save_checkpoint stores numpy arrays
    state = torch.load(path, weights_only=True)
    assert tuple(state["obs"].shape) == (7, 2), "only the filled part is saved"

    restored = off_policy.ReplayBuffer(obs_dim=2, act_dim=1, size=1000)
    restored.load_state_dict(state)
    assert (restored.ptr, restored.size) == (buf.ptr, buf.size)
    for name in ("obs_buf", "obs2_buf", "act_buf", "rew_buf", "done_buf"):
        np.testing.assert_array_equal(getattr(restored, name), getattr(buf, name))
    np.random.seed(3)
    a = buf.sample_batch(5)
    np.random.seed(3)
    b = restored.sample_batch(5)
    for key in a:
        torch.testing.assert_close(a[key], b[key])

    too_small = off_policy.ReplayBuffer(obs_dim=2, act_dim=1, size=5)
    with pytest.raises(UserError, match="replay_size"):
        too_small.load_state_dict(state)


# ----------------------------------------------------------------------------------------------------------
# A tiny environment whose observations tell where we are: [episode number, step within the episode].
# ----------------------------------------------------------------------------------------------------------

class CountingEnv(gym.Env):
    """Episode k terminates after ``terminate_after[k % len]`` steps (None: never terminates)."""

    def __init__(self, terminate_after=(7,)):
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.terminate_after = terminate_after
        self.episode, self.step_in_episode, self.total_steps = -1, 0, 0

    def _obs(self):
        return np.array([self.episode, self.step_in_episode], dtype=np.float32)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.episode += 1
        self.step_in_episode = 0
        return self._obs(), {}

    def step(self, action):
        self.step_in_episode += 1
        self.total_steps += 1
        limit = self.terminate_after[self.episode % len(self.terminate_after)]
        terminated = limit is not None and self.step_in_episode >= limit
        return self._obs(), 1.0, terminated, False, {}


def run_loop(tmp_path, env, update, steps=50, start_steps=10, update_after=10, update_every=None, max_ep_len=1000,
             replay_size=1000):
    """Run train_loop for one epoch on ``env`` with a zero policy and a fake ``update``."""
    logger = EpochLogger(output_dir=str(tmp_path / "run"))
    buf = off_policy.ReplayBuffer(2, 1, replay_size)
    env.reset(seed=0)
    off_policy.train_loop(env, CountingEnv(), logger, buf, lambda obs, det: np.zeros(1, dtype=np.float32),
                          update, checkpoint_items={}, log_keys={}, steps_per_epoch=steps, epochs=1,
                          start_steps=start_steps, update_after=update_after, batch_size=4,
                          max_ep_len=max_ep_len, num_test_episodes=1,
                          update_every=update_every, save_freq=1)
    return buf, logger


def test_default_schedule_updates_at_episode_ends_once_per_step_after_update_after(tmp_path):
    env = CountingEnv(terminate_after=(7,))
    when, timers = [], []
    run_loop(tmp_path, env, lambda batch, timer: (when.append(env.total_steps), timers.append(timer)),
             steps=50, start_steps=30, update_after=10)
    # Episodes end at steps 7, 14, ..., 49. Steps 1..10 are collected before learning starts; the episode
    # ending at 14 had 4 steps after them, each later one 7; step 50 is still pending when the run ends.
    # Steps 1..30 take random actions, but updates run during them once update_after is passed (Spinning
    # Up's PyTorch convention).
    expected = {14: 4, 21: 7, 28: 7, 35: 7, 42: 7, 49: 7}
    assert {t: when.count(t) for t in set(when)} == expected
    assert sum(when.count(t) for t in (14, 21, 28)) == 18, "updates also run during the random start_steps"
    assert timers == list(range(len(when)))   # the timer counts updates over the whole run


def test_update_after_equal_to_start_steps_learns_only_once_the_policy_acts(tmp_path):
    env = CountingEnv(terminate_after=(7,))
    when = []
    run_loop(tmp_path, env, lambda batch, timer: when.append(env.total_steps), steps=50, start_steps=20,
             update_after=20)
    # Steps 21..49 are counted: 1 at the episode end at 21, then 7 at 28, ..., 49.
    assert {t: when.count(t) for t in set(when)} == {21: 1, 28: 7, 35: 7, 42: 7, 49: 7}


def test_update_every_schedule_runs_n_updates_every_n_steps(tmp_path):
    env = CountingEnv(terminate_after=(7,))
    when = []
    run_loop(tmp_path, env, lambda batch, timer: when.append(env.total_steps), steps=50, start_steps=10,
             update_after=10, update_every=5)
    assert {t: when.count(t) for t in set(when)} == {t: 5 for t in range(15, 51, 5)}


def test_updates_due_is_the_single_schedule_rule():
    assert off_policy.updates_due(episode_over=False, pending=30, update_every=None) == 0
    assert off_policy.updates_due(episode_over=True, pending=30, update_every=None) == 30
    assert off_policy.updates_due(episode_over=True, pending=3, update_every=4) == 0
    assert off_policy.updates_due(episode_over=False, pending=4, update_every=4) == 4


def test_updates_run_with_denormals_flushed_and_the_setting_is_restored_afterwards(tmp_path):
    # 1e-30 * 1e-10 = 1e-40 is a float32 denormal: zero when flushing, a tiny nonzero number otherwise.
    def tiny_product():
        return (torch.tensor(1e-30) * torch.tensor(1e-10)).item()

    assert tiny_product() != 0.0, "flushing must be off before the run (the default)"
    seen = []
    run_loop(tmp_path, CountingEnv(terminate_after=(7,)), lambda batch, timer: seen.append(tiny_product()),
             steps=30, start_steps=10)
    assert len(seen) > 0 and all(value == 0.0 for value in seen)
    assert tiny_product() != 0.0, "the loop must restore the caller's setting"


def test_denormal_context_restores_the_setting_even_after_an_exception():
    with pytest.raises(RuntimeError):
        with off_policy.denormals_flushed_to_zero():
            assert off_policy._flushing_denormals()
            raise RuntimeError("an update failed")
    assert not off_policy._flushing_denormals()


def test_diagnostic_array_is_a_detached_copy():
    q = torch.tensor([1.0, 2.0, 3.0], requires_grad=True) * 2
    arr = off_policy.diagnostic_array(q)
    assert isinstance(arr, np.ndarray) and arr.dtype == np.float32 and arr.tolist() == [2.0, 4.0, 6.0]
    with torch.no_grad():
        q.add_(1.0)                 # a view would change with the tensor; the copy must not
    assert arr.tolist() == [2.0, 4.0, 6.0]


def test_polyak_update_on_whole_and_partial_parameter_lists():
    torch.manual_seed(0)
    net, net_targ = torch.nn.Linear(3, 2), torch.nn.Linear(3, 2)
    before = [p.detach().clone() for p in net_targ.parameters()]
    expected = [0.9 * t + 0.1 * p.detach() for p, t in zip(net.parameters(), before)]
    off_policy.polyak_update(list(net.parameters()), list(net_targ.parameters()), polyak=0.9)
    for p_targ, e in zip(net_targ.parameters(), expected):
        torch.testing.assert_close(p_targ.detach(), e)
    # Lists may hold only part of the parameters: the others must not move.
    bias_before = net_targ.bias.detach().clone()
    expected_weight = 0.5 * net_targ.weight.detach() + 0.5 * net.weight.detach()
    off_policy.polyak_update([net.weight], [net_targ.weight], polyak=0.5)
    torch.testing.assert_close(net_targ.weight.detach(), expected_weight)
    assert torch.equal(net_targ.bias.detach(), bias_before)


def test_terminated_truncated_and_max_ep_len_are_stored_correctly(tmp_path):
    # Even episodes terminate after 3 steps; odd ones never do and are cut by the time limit after 5.
    # (Episode 0 is the seeding reset in run_loop; training starts with episode 1.)
    env = gym.wrappers.TimeLimit(CountingEnv(terminate_after=(3, None)), max_episode_steps=5)
    batches = []
    buf, logger = run_loop(tmp_path, env, lambda batch, timer: batches.append(batch), steps=16, start_steps=0,
                           update_after=0)
    n = buf.size
    obs, obs2, done = buf.obs_buf[:n], buf.obs2_buf[:n], buf.done_buf[:n]
    np.testing.assert_array_equal(obs[:, 0], [1] * 5 + [2] * 3 + [3] * 5 + [4] * 3)
    np.testing.assert_array_equal(obs2[:, 1], obs[:, 1] + 1)   # s' is the state after s, not after a reset
    # done is 1 only for the true terminal transitions (step 3 of even episodes), not for truncations.
    np.testing.assert_array_equal(np.flatnonzero(done), [7, 15])
    assert len(batches) == 16                                     # one update per step, episodes all ended

    # The max_ep_len cut is an episode end (updates happen) but not a terminal state either.
    env = CountingEnv(terminate_after=(None,))
    buf, _ = run_loop(tmp_path, env, lambda batch, timer: None, steps=12, start_steps=0, update_after=0,
                      max_ep_len=4)
    np.testing.assert_array_equal(buf.obs_buf[:12, 0], [1] * 4 + [2] * 4 + [3] * 4)
    assert buf.done_buf[:12].sum() == 0


# ----------------------------------------------------------------------------------------------------------
# Input checks.
# ----------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("algo", ACTOR_CRITIC)
def test_discrete_action_space_is_a_user_error(algo, tmp_path):
    with pytest.raises(UserError, match=r"continuous \(Box\) action space.*vpg, trpo or ppo") as info:
        getattr(spinup_lite, algo)(lambda: gym.make("CartPole-v1"), logger_kwargs=dict(output_dir=str(tmp_path)))
    assert "\n" not in str(info.value)


def test_asymmetric_action_bounds_are_a_user_error():
    space = spaces.Box(low=np.array([0.0], dtype=np.float32), high=np.array([1.0], dtype=np.float32), dtype=np.float32)
    with pytest.raises(UserError, match="RescaleAction"):
        off_policy.check_action_space(space, "SAC")


@pytest.mark.parametrize("algo", ACTOR_CRITIC)
def test_more_than_one_process_is_a_user_error(algo, monkeypatch, tmp_path):
    monkeypatch.setattr(parallel, "setup_pytorch_for_parallel", lambda: None)
    monkeypatch.setattr(parallel, "num_procs", lambda: 2)
    with pytest.raises(UserError, match="one process; use vpg, trpo or ppo for --cpu N"):
        getattr(spinup_lite, algo)(lambda: gym.make("Pendulum-v1"), logger_kwargs=dict(output_dir=str(tmp_path)))


def test_bad_update_every_is_a_user_error(tmp_path):
    with pytest.raises(UserError, match="update_every"):
        run_loop(tmp_path, CountingEnv(), lambda batch, timer: None, update_every=0)


def test_bad_update_after_is_a_user_error(tmp_path):
    with pytest.raises(UserError, match="update_after"):
        run_loop(tmp_path, CountingEnv(), lambda batch, timer: None, update_after=-1)


def test_check_batch_shapes_refuses_a_critic_output_of_shape_batch_by_1():
    data = dict(rew=torch.zeros(5))
    off_policy.check_batch_shapes(data, q=torch.zeros(5), q_pi_targ=torch.zeros(5))   # fine
    with pytest.raises(UserError, match=r"^q has shape \[5, 1\] but the loss needs \[5\]") as info:
        off_policy.check_batch_shapes(data, q=torch.zeros(5, 1))
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("algo", ACTOR_CRITIC)
def test_a_critic_returning_batch_by_1_is_refused_by_the_losses(algo, tmp_path):
    core = importlib.import_module("spinup_lite.algos.%s.core" % algo)

    class UnsqueezedCritic(core.MLPActorCritic):
        """The default actor-critic, except that its Q-functions keep their last dimension: [B, 1]."""

        def __init__(self, observation_space, action_space, **kwargs):
            super().__init__(observation_space, action_space, **kwargs)
            for name in ("q", "q1", "q2"):
                if hasattr(self, name):
                    q = getattr(self, name)
                    q.forward = lambda obs, act, q=q: q.q(torch.cat([obs, act], dim=-1))

    with pytest.raises(UserError, match=r"has shape \[32, 1\] but the loss needs \[32\]"):
        getattr(spinup_lite, algo)(pendulum, actor_critic=UnsqueezedCritic, epochs=1,
                                   logger_kwargs=dict(output_dir=str(tmp_path)), **SMALL)


def test_fused_adam_matches_torch_adam_exactly_and_keeps_its_state_dict():
    torch.manual_seed(0)
    nets = [torch.nn.Linear(4, 3) for _ in range(2)]
    nets[1].load_state_dict(nets[0].state_dict())
    reference = torch.optim.Adam(nets[0].parameters(), lr=0.01, fused=True)
    fast = off_policy.FusedAdam(nets[1].parameters(), lr=0.01)
    x = torch.randn(8, 4)
    for step in range(5):
        for net, opt in zip(nets, (reference, fast)):
            opt.zero_grad()
            (net(x) ** 2).sum().backward()
            opt.step()
        for p, q in zip(nets[0].parameters(), nets[1].parameters()):
            assert torch.equal(p, q), "step %d" % step
    # A state_dict round trip through a file (what resuming does) keeps it exact: the cached state lists
    # are rebuilt from the loaded tensors.
    saved = io.BytesIO()
    torch.save(fast.state_dict(), saved)
    saved.seek(0)
    fast.load_state_dict(torch.load(saved, weights_only=True))
    for net, opt in zip(nets, (reference, fast)):
        opt.zero_grad()
        (net(x) ** 2).sum().backward()
        opt.step()
    for p, q in zip(nets[0].parameters(), nets[1].parameters()):
        assert torch.equal(p, q)
    assert fast.state_dict()["state"][0]["step"].item() == 6


# ----------------------------------------------------------------------------------------------------------
# Saving, loading and resuming (small networks, a few hundred steps).
# ----------------------------------------------------------------------------------------------------------

SMALL = dict(ac_kwargs=dict(hidden_sizes=(16, 16)), steps_per_epoch=200, start_steps=100, update_after=100,
             batch_size=32, num_test_episodes=1, max_ep_len=200)
EXTRA = dict(ddpg={}, td3={}, sac=dict(alpha="auto"))


def pendulum():
    return gym.make("Pendulum-v1")


@pytest.mark.parametrize("algo", ACTOR_CRITIC)
def test_a_short_run_makes_one_update_per_step_after_update_after(algo, tmp_path):
    # Pendulum's episodes last 200 steps: the only episode end is at step 200, where the 150 steps after
    # update_after=50 give 150 updates; 100 of them come while actions are still random (start_steps=150).
    run_dir = str(tmp_path / algo)
    getattr(spinup_lite, algo)(pendulum, epochs=2, logger_kwargs=dict(output_dir=run_dir),
                               **dict(SMALL, steps_per_epoch=100, start_steps=150, update_after=50),
                               **EXTRA[algo])
    checkpoint = logx.load_torch_file(osp.join(run_dir, "pyt_save", "checkpoint.pt"), "")
    assert (int(checkpoint["t"]), int(checkpoint["num_updates"])) == (200, 150)


@pytest.mark.parametrize("algo", ACTOR_CRITIC)
def test_saved_model_loads_with_load_actor_critic(algo, tmp_path):
    run_dir = str(tmp_path / algo)
    ac = getattr(spinup_lite, algo)(pendulum, epochs=1, logger_kwargs=dict(output_dir=run_dir), **SMALL,
                                    **EXTRA[algo])
    assert osp.exists(osp.join(run_dir, "env.json"))
    loaded = logx.load_actor_critic(run_dir)
    assert type(loaded) is type(ac)
    obs = torch.randn(5, 3)
    np.testing.assert_array_equal(loaded.act(obs, deterministic=True), ac.act(obs, deterministic=True))
    actions = loaded.act(obs, deterministic=True)
    assert actions.shape == (5, 1) and np.all(np.abs(actions) <= 2.0)


@pytest.mark.parametrize("algo", ACTOR_CRITIC)
def test_resume_reproduces_an_uninterrupted_run(algo, tmp_path):
    train = getattr(spinup_lite, algo)
    straight, interrupted = str(tmp_path / "straight"), str(tmp_path / "interrupted")
    train(pendulum, epochs=3, logger_kwargs=dict(output_dir=straight), **SMALL, **EXTRA[algo])
    train(pendulum, epochs=2, logger_kwargs=dict(output_dir=interrupted), **SMALL, **EXTRA[algo])
    train(pendulum, epochs=3, logger_kwargs=dict(output_dir=interrupted, resume=True), **SMALL, **EXTRA[algo])

    def rows(run_dir):
        with open(osp.join(run_dir, "progress.txt")) as f:
            lines = [line.rstrip("\n").split("\t") for line in f]
        header, values = lines[0], lines[1:]
        keep = [j for j, key in enumerate(header) if key != "Time"]
        return [header[j] for j in keep], [[row[j] for j in keep] for row in values]

    header, expected = rows(straight)
    header_resumed, got = rows(interrupted)
    assert header_resumed == header and len(got) == 3
    # Episodes end exactly at the epoch boundaries (200 steps), so nothing is lost by resuming and all
    # random streams are restored: the rows must match to the last digit.
    assert got == expected
    # Updates happened after the resume (the losses of epoch 3 are numbers, not NaN).
    assert "nan" not in got[2][header.index("LossQ")]
