"""DQN: each target of its papers on a hand-made batch (Mnih 2015, van Hasselt 2016, Wang 2016, n-step
returns per Sutton & Barto with truncation and termination inside the window), the schedule, the checks,
saving and exact resuming, and short learning runs on CartPole."""
import os.path as osp
import time

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces

from spinup_lite.algos.dqn import core, dqn
from spinup_lite.utils import logx
from spinup_lite.utils.errors import UserError
from spinup_lite.utils.test_policy import load_get_action

torch.set_num_threads(1)

GAMMA = 0.5


# ----------------------------------------------------------------------------------------------------------
# Targets on a hand-made batch. The "networks" are tables: Q(s, .) depends on the one number s.
# ----------------------------------------------------------------------------------------------------------

def target_table(obs):
    """Q_targ(s', .) for s' = 0, 1, 2: rows [1, 5, 2], [4, 3, 0], [-2, -1, -3]."""
    table = torch.tensor([[1.0, 5.0, 2.0], [4.0, 3.0, 0.0], [-2.0, -1.0, -3.0]])
    return table[obs[:, 0].long()]


def online_table(obs):
    """Q(s, .): the online network prefers action 2 in s' = 0, action 1 in 1, action 0 in 2."""
    table = torch.tensor([[0.0, 1.0, 9.0], [0.0, 7.0, 1.0], [8.0, 0.0, 1.0]])
    return table[obs[:, 0].long()]


def hand_made_batch():
    return dict(obs=torch.tensor([[0.0], [1.0], [2.0]]), act=torch.tensor([1, 0, 2]),
                rew=torch.tensor([1.0, -1.0, 2.0]), obs2=torch.tensor([[0.0], [1.0], [2.0]]),
                done=torch.tensor([0.0, 0.0, 1.0]), discount=torch.tensor([GAMMA, GAMMA ** 2, GAMMA]))


def test_dqn_target_is_reward_plus_discounted_max_of_the_target_network():
    y = dqn.compute_targets(target_table, hand_made_batch(), GAMMA)
    # Row 0: 1 + 0.5 * max(1, 5, 2) = 3.5. Row 1 (discount 0.25): -1 + 0.25 * 4 = 0. Row 2 is terminal: 2.
    assert y.tolist() == [3.5, 0.0, 2.0]
    # A one-step batch without 'discount' discounts by gamma.
    batch = {k: v for k, v in hand_made_batch().items() if k != "discount"}
    assert dqn.compute_targets(target_table, batch, GAMMA).tolist() == [3.5, 1.0, 2.0]


def test_double_dqn_target_evaluates_the_online_networks_choice_with_the_target_network():
    y = dqn.compute_targets(target_table, hand_made_batch(), GAMMA, double=True, q_net=online_table)
    # Online argmax: 2 in s'=0, 1 in s'=1, 0 in s'=2. Q_targ there: 2, 3, (terminal).
    assert y.tolist() == [1 + 0.5 * 2.0, -1 + 0.25 * 3.0, 2.0]
    plain = dqn.compute_targets(target_table, hand_made_batch(), GAMMA)
    assert (y <= plain).all() and (y < plain).any(), "double never exceeds the max, here it is below it"
    with pytest.raises(ValueError, match="q_net"):
        dqn.compute_targets(target_table, hand_made_batch(), GAMMA, double=True)


def test_loss_is_huber_or_mse_between_q_of_the_taken_action_and_the_target():
    batch = hand_made_batch()
    # Q(s, a) for (s, a) = (0, 1), (1, 0), (2, 2): 1, 0, 1. Targets 3.5, 0, 2: errors -2.5, 0, -1.
    loss, info = dqn.compute_loss_q(online_table, target_table, batch, GAMMA, loss="huber")
    assert info["QVals"].tolist() == [1.0, 0.0, 1.0]
    assert loss.item() == pytest.approx(((2.5 - 0.5) + 0.0 + 0.5) / 3)     # |e| - 1/2 above 1, e^2/2 below
    loss, _ = dqn.compute_loss_q(online_table, target_table, batch, GAMMA, loss="mse")
    assert loss.item() == pytest.approx((2.5 ** 2 + 0 + 1) / 3)
    loss, _ = dqn.compute_loss_q(online_table, target_table, batch, GAMMA, double=True, loss="mse")
    assert loss.item() == pytest.approx(((1 - 2.0) ** 2 + (0 + 0.25) ** 2 + (1 - 2) ** 2) / 3)


def test_a_target_of_shape_batch_by_1_is_refused(monkeypatch):
    # e.g. max(-1, keepdim=True) in the target: [B, 1] against Q's [B] would broadcast to [B, B].
    original = dqn.compute_targets
    monkeypatch.setattr(dqn, "compute_targets", lambda *a, **k: original(*a, **k).unsqueeze(-1))
    with pytest.raises(UserError, match=r"^y has shape \[3, 1\] but the loss needs \[3\]"):
        dqn.compute_loss_q(online_table, target_table, hand_made_batch(), GAMMA)


def test_dueling_q_is_value_plus_advantage_minus_its_mean():
    torch.manual_seed(0)
    net = core.MLPQFunction(spaces.Box(-1, 1, (3,)), spaces.Discrete(4), hidden_sizes=(8,), dueling=True)
    obs = torch.randn(5, 3)
    v, adv = net.value_and_advantage(obs)
    assert v.shape == (5,) and adv.shape == (5, 4)
    q = net(obs)
    for i in range(5):        # Wang et al. 2016, eq. (9), value by value
        for a in range(4):
            assert q[i, a].item() == pytest.approx(v[i].item() + adv[i, a].item() - adv[i].mean().item(), abs=1e-6)
    torch.testing.assert_close(q.mean(-1), v)         # the mean advantage is 0, so V is the mean of Q
    plain = core.MLPQFunction(spaces.Box(-1, 1, (3,)), spaces.Discrete(4), hidden_sizes=(8,))
    assert plain(obs).shape == (5, 4)
    with pytest.raises(AttributeError, match="dueling=True"):
        plain.value_and_advantage(obs)


def test_act_is_greedy_without_epsilon_and_uniform_with_epsilon_one():
    net = core.MLPQFunction(spaces.Box(-1, 1, (2,)), spaces.Discrete(3), hidden_sizes=(8,))
    obs = torch.randn(6, 2)
    np.testing.assert_array_equal(net.act(obs), net(obs).argmax(-1).numpy())
    assert net.act(obs[0]) == int(net(obs[0]).argmax()) and isinstance(net.act(obs[0]), int)
    assert net.act(obs[0], deterministic=True) == net.act(obs[0])
    np.random.seed(0)
    counts = np.bincount([net.act(obs[0], epsilon=1.0) for _ in range(3000)], minlength=3)
    assert counts.min() > 900, counts


def test_clip_grad_norm_gives_torchs_numbers_exactly():
    torch.manual_seed(0)
    nets = [torch.nn.Sequential(torch.nn.Linear(3, 8), torch.nn.ReLU(), torch.nn.Linear(8, 2)) for _ in range(2)]
    nets[1].load_state_dict(nets[0].state_dict())
    x = torch.randn(16, 3) * 10
    for net in nets:
        (net(x) ** 2).sum().backward()
    norm = torch.nn.utils.clip_grad_norm_(nets[0].parameters(), 1.0, foreach=True)
    assert norm > 1.0, "the example must need clipping"
    dqn.clip_grad_norm(list(nets[1].parameters()), 1.0)
    for p, q in zip(nets[0].parameters(), nets[1].parameters()):
        assert torch.equal(p.grad, q.grad)
    before = [p.grad.clone() for p in nets[1].parameters()]
    dqn.clip_grad_norm(list(nets[1].parameters()), 100.0)       # below the limit: unchanged
    assert all(torch.equal(a, p.grad) for a, p in zip(before, nets[1].parameters()))


def test_linear_epsilon_schedule():
    values = [dqn.linear_epsilon(t, 1.0, 0.1, 100) for t in (0, 50, 100, 1000)]
    assert values == pytest.approx([1.0, 0.55, 0.1, 0.1])
    assert dqn.linear_epsilon(0, 1.0, 0.1, 0) == 0.1


def test_gradient_steps_due_every_train_every_steps_after_learning_starts():
    due = [dqn.gradient_steps_due(t, learning_starts=4, train_every=2, gradient_steps=3) for t in range(1, 11)]
    assert due == [0, 0, 0, 0, 0, 3, 0, 3, 0, 3]   # t = 1..10: none up to t = 4, then at every even t
    assert [dqn.gradient_steps_due(t, 0, 1, 1) for t in (1, 2, 3)] == [1, 1, 1]


# ----------------------------------------------------------------------------------------------------------
# n-step transitions: R = r_t + g r_{t+1} + ... (m terms), s' = s_{t+m}, discount = g^m, d = terminated.
# ----------------------------------------------------------------------------------------------------------

def run_episode(buf, rewards, terminated):
    """Store an episode whose state s_k is [k] and whose k-th reward is rewards[k]; it ends after the last
    reward by termination (True) or by a time limit (False, then end_episode())."""
    for k, rew in enumerate(rewards):
        last = k == len(rewards) - 1
        buf.store(np.array([k]), k % 2, rew, np.array([k + 1]), terminated and last)
    buf.end_episode()


def rows(buf):
    return [(int(buf.obs_buf[i, 0]), buf.rew_buf[i].item(), int(buf.obs2_buf[i, 0]), buf.done_buf[i].item(),
             buf.discount_buf[i].item()) for i in range(buf.size)]


def test_n_step_transitions_inside_an_episode_and_at_a_termination():
    buf = dqn.NStepReplayBuffer(obs_dim=1, size=100, gamma=GAMMA, n_step=3)
    run_episode(buf, [1.0, 2.0, 4.0, 8.0, 16.0], terminated=True)
    assert rows(buf) == [
        (0, 1 + 0.5 * 2 + 0.25 * 4, 3, 0.0, 0.125),      # full windows bootstrap from s_{t+3} with g^3
        (1, 2 + 0.5 * 4 + 0.25 * 8, 4, 0.0, 0.125),
        (2, 4 + 0.5 * 8 + 0.25 * 16, 5, 1.0, 0.125),     # its window ends at the terminal s_5: d = 1
        (3, 8 + 0.5 * 16, 5, 1.0, 0.25),                 # cut by the termination: 2 rewards, d = 1
        (4, 16.0, 5, 1.0, 0.5),
    ]
    np.testing.assert_array_equal(buf.act_buf[:5], [0, 1, 0, 1, 0])


def test_n_step_windows_cut_by_a_time_limit_bootstrap_from_the_last_state():
    buf = dqn.NStepReplayBuffer(obs_dim=1, size=100, gamma=GAMMA, n_step=3)
    run_episode(buf, [1.0, 2.0, 4.0, 8.0], terminated=False)
    run_episode(buf, [3.0], terminated=True)                 # the next episode starts a fresh window
    assert rows(buf) == [
        (0, 1 + 0.5 * 2 + 0.25 * 4, 3, 0.0, 0.125),
        (1, 2 + 0.5 * 4 + 0.25 * 8, 4, 0.0, 0.125),
        (2, 4 + 0.5 * 8, 4, 0.0, 0.25),                  # truncated: 2 rewards, d = 0, bootstrap from s_4
        (3, 8.0, 4, 0.0, 0.5),
        (0, 3.0, 1, 1.0, 0.5),
    ]
    # The targets computed from these rows: R + g^m (1 - d) max Q_targ(s'), here with Q_targ(s', .) = s'.
    batch = {key: tensor[:5] for key, tensor in buf._tensors.items()}
    y = dqn.compute_targets(lambda obs: obs.expand(-1, 2), batch, GAMMA)
    assert y.tolist() == [3 + 0.125 * 3, 6 + 0.125 * 4, 8 + 0.25 * 4, 8 + 0.5 * 4, 3.0]


def test_one_step_buffer_is_the_plain_replay_buffer():
    buf = dqn.NStepReplayBuffer(obs_dim=1, size=100, gamma=GAMMA, n_step=1)
    run_episode(buf, [1.0, 2.0], terminated=False)
    run_episode(buf, [5.0], terminated=True)
    assert rows(buf) == [(0, 1.0, 1, 0.0, 0.5), (1, 2.0, 2, 0.0, 0.5), (0, 5.0, 1, 1.0, 0.5)]
    batch = buf.sample_batch(8)
    assert batch["act"].dtype == torch.int64 and batch["act"].shape == (8,)
    assert set(batch) == {"obs", "obs2", "act", "rew", "done", "discount"}


# ----------------------------------------------------------------------------------------------------------
# Checks of the spaces and the arguments: one line each.
# ----------------------------------------------------------------------------------------------------------

class ImageEnv(gym.Env):
    observation_space = spaces.Box(0, 1, (4, 4))
    action_space = spaces.Discrete(2)


@pytest.mark.parametrize("env_fn, message", [
    (lambda: gym.make("Pendulum-v1"), r"^DQN needs a discrete \(Discrete\) action space but the environment's "
                                      r"is Box; use ddpg, td3, sac"),
    (ImageEnv, r"^DQN needs observations that are flat vectors .*FlattenObservation"),
])
def test_a_wrong_action_or_observation_space_is_one_line(env_fn, message, tmp_path):
    with pytest.raises(UserError, match=message) as info:
        dqn.dqn(env_fn, logger_kwargs=dict(output_dir=str(tmp_path)))
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("kwargs, message", [
    (dict(n_step=0), "n_step must be a whole number >= 1"),
    (dict(train_every=0), "train_every must be a whole number >= 1"),
    (dict(eps_end=1.5), "eps_end must be a number >= 0 and <= 1"),
    (dict(loss="l1"), "loss must be 'huber' or 'mse'"),
    (dict(polyak=1.5), "polyak must be a number >= 0 and <= 1 or None"),
    (dict(target_update_every=0), "target_update_every must be a whole number >= 1"),
    (dict(max_grad_norm=0.0), "max_grad_norm must be a number > 0"),
])
def test_bad_arguments_are_one_line(kwargs, message, tmp_path):
    with pytest.raises(UserError, match="^dqn: " + message):
        dqn.dqn(lambda: gym.make("CartPole-v1"), logger_kwargs=dict(output_dir=str(tmp_path)), **kwargs)


# ----------------------------------------------------------------------------------------------------------
# The loop: schedule, target copies, saving and exact resuming.
# ----------------------------------------------------------------------------------------------------------

class ChainEnv(gym.Env):
    """Episodes of exactly 10 steps with random 2-D observations (from the env's seeded RNG); reward 1 for
    action 1. Ends by termination or, with ``truncate=True``, by truncation."""
    observation_space = spaces.Box(-1, 1, (2,))
    action_space = spaces.Discrete(2)

    def __init__(self, truncate=False):
        self.truncate = truncate

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.k = 0
        return self.np_random.uniform(-1, 1, 2).astype(np.float32), {}

    def step(self, action):
        self.k += 1
        end = self.k == 10
        obs = self.np_random.uniform(-1, 1, 2).astype(np.float32)
        return obs, float(action == 1), end and not self.truncate, end and self.truncate, {}


SMALL = dict(ac_kwargs=dict(hidden_sizes=(16,)), steps_per_epoch=100, learning_starts=20, batch_size=16,
             num_test_episodes=1, eps_decay_steps=150)


def checkpoint_of(run_dir):
    return logx.load_torch_file(osp.join(run_dir, "pyt_save", "checkpoint.pt"), "")


@pytest.mark.parametrize("truncate", [False, True])
def test_the_loop_stores_n_step_transitions_and_ends_windows_at_episode_ends(truncate, tmp_path):
    dqn.dqn(lambda: ChainEnv(truncate), epochs=1, n_step=3, logger_kwargs=dict(output_dir=str(tmp_path)),
            **dict(SMALL, learning_starts=1000))
    buffer = checkpoint_of(str(tmp_path))["replay_buffer"]
    assert int(buffer["size"]) == 100        # every step gives one transition, the last of each episode too
    discounts = buffer["discount"].numpy().reshape(10, 10)
    np.testing.assert_allclose(discounts[:, :8], 0.99 ** 3, rtol=1e-6)
    np.testing.assert_allclose(discounts[:, 8:], [[0.99 ** 2, 0.99]] * 10, rtol=1e-6)   # windows cut by the end
    done = buffer["done"].numpy().reshape(10, 10)
    assert done[:, :7].sum() == 0 and done[:, 7:].sum() == (0 if truncate else 30)


def test_hard_target_copy_every_target_update_every_steps_and_polyak(tmp_path):
    def nets(run_dir, **kwargs):
        dqn.dqn(ChainEnv, epochs=1, logger_kwargs=dict(output_dir=run_dir), **SMALL, **kwargs)
        state = checkpoint_of(run_dir)
        return state["q_net"], state["q_targ"]

    # Copied at step 100, the last one: the target equals the network.
    q, q_targ = nets(str(tmp_path / "copy100"), target_update_every=50)
    assert all(torch.equal(q[k], q_targ[k]) for k in q)
    # Last copied at step 60; updates at steps 64 ... 100 moved the network since.
    q, q_targ = nets(str(tmp_path / "copy60"), target_update_every=60)
    assert not any(torch.equal(q[k], q_targ[k]) for k in q)
    # Polyak averaging: the target moves (it is no longer its initial value) but lags behind.
    torch.manual_seed(0)
    initial = core.MLPQFunction(ChainEnv.observation_space, ChainEnv.action_space, hidden_sizes=(16,)).state_dict()
    q, q_targ = nets(str(tmp_path / "polyak"), polyak=0.9, target_update_every=1)
    assert not any(torch.equal(q[k], q_targ[k]) or torch.equal(initial[k], q_targ[k]) for k in q)


def test_one_round_of_gradient_steps_every_train_every_steps(tmp_path, monkeypatch):
    calls = []
    original = dqn.compute_loss_q
    monkeypatch.setattr(dqn, "compute_loss_q", lambda *a, **k: calls.append(1) or original(*a, **k))
    dqn.dqn(ChainEnv, epochs=1, train_every=8, gradient_steps=3, logger_kwargs=dict(output_dir=str(tmp_path)),
            **SMALL)
    assert len(calls) == 3 * len(range(24, 101, 8))      # t = 24, 32, ..., 96: after learning_starts=20


def test_progress_columns_and_a_model_that_test_policy_runs_greedily(tmp_path):
    run_dir = str(tmp_path)
    q_net = dqn.dqn(ChainEnv, epochs=2, dueling=True, double=True, logger_kwargs=dict(output_dir=run_dir),
                    **SMALL)
    with open(osp.join(run_dir, "progress.txt")) as f:
        header = f.readline().rstrip("\n").split("\t")
    assert header == ["Epoch", "AverageEpRet", "StdEpRet", "MaxEpRet", "MinEpRet", "AverageTestEpRet",
                      "StdTestEpRet", "MaxTestEpRet", "MinTestEpRet", "EpLen", "TestEpLen", "TotalEnvInteracts",
                      "AverageQVals", "StdQVals", "MaxQVals", "MinQVals", "LossQ", "Epsilon", "Time"]
    loaded = logx.load_actor_critic(run_dir)
    assert type(loaded) is core.MLPQFunction and loaded.dueling
    obs = torch.randn(7, 2)
    np.testing.assert_array_equal(loaded.act(obs), q_net.act(obs))
    get_action = load_get_action(run_dir)          # what test_policy runs, without -d too: greedy
    assert [get_action(o.numpy()) for o in obs] == list(q_net.act(obs))


def test_resume_reproduces_an_uninterrupted_run(tmp_path):
    straight, interrupted = str(tmp_path / "straight"), str(tmp_path / "interrupted")
    options = dict(SMALL, n_step=2, double=True)
    dqn.dqn(ChainEnv, epochs=3, logger_kwargs=dict(output_dir=straight), **options)
    dqn.dqn(ChainEnv, epochs=2, logger_kwargs=dict(output_dir=interrupted), **options)
    dqn.dqn(ChainEnv, epochs=3, logger_kwargs=dict(output_dir=interrupted, resume=True), **options)

    def table(run_dir):
        with open(osp.join(run_dir, "progress.txt")) as f:
            lines = [line.rstrip("\n").split("\t") for line in f]
        keep = [j for j, key in enumerate(lines[0]) if key != "Time"]
        return [[row[j] for j in keep] for row in lines]

    expected, got = table(straight), table(interrupted)
    assert len(got) == 4 and got == expected     # episodes end at epoch boundaries: identical to the digit
    assert "nan" not in got[3][got[0].index("LossQ")]


# ----------------------------------------------------------------------------------------------------------
# Learning (fixed seeds).
# ----------------------------------------------------------------------------------------------------------

def greedy_returns(tmp_path):
    with open(tmp_path / "progress.txt") as f:
        header, *rows = [line.rstrip("\n").split("\t") for line in f]
    return [float(row[header.index("AverageTestEpRet")]) for row in rows]


# The RL Zoo's tuned CartPole-v1 settings (hyperparams/dqn.yml: 128 gradient steps every 256 env steps, target
# copied every 10 steps, epsilon 1 -> 0.04 over 8000 steps, lr 2.3e-3, (256, 256) ReLU), at 30k of its 50k steps.
CARTPOLE = dict(ac_kwargs=dict(hidden_sizes=(256, 256)), steps_per_epoch=2500, epochs=12, lr=2.3e-3, batch_size=64,
                learning_starts=1000, train_every=256, gradient_steps=128, target_update_every=10,
                eps_decay_steps=8000, eps_end=0.04, num_test_episodes=5)


@pytest.mark.learning
def test_dqn_learns_cartpole(tmp_path):
    start = time.time()
    dqn.dqn(lambda: gym.make("CartPole-v1"), seed=0, logger_kwargs=dict(output_dir=str(tmp_path)), **CARTPOLE)
    returns = greedy_returns(tmp_path)
    print("DQN CartPole AverageTestEpRet per epoch:", [round(r) for r in returns], "in %.0f s" % (time.time() - start))
    # The greedy policy of an untrained network balances for about 10 steps; 475 is the CartPole-v1 threshold.
    assert max(returns) >= 475, "the greedy policy reaches 475 (of 500) in some epoch"



# The three options together, with Polyak-averaged targets and one gradient step every 2 env steps. 11 epochs:
# with seed 0 the greedy returns per epoch were [103, 157, 158, 205, 172, 197, 220, 315, 376, 500, 500, 500] at
# 12, so the 12th added nothing but CI time; 11 keeps one epoch of margin after the first 500 (nothing in the run
# depends on the number of epochs: the first 11 rows are those of the 12-epoch run).
CARTPOLE_RAINBOW_LIKE = dict(ac_kwargs=dict(hidden_sizes=(64, 64)), steps_per_epoch=2500, epochs=11, lr=1e-3,
                             batch_size=64, learning_starts=1000, train_every=2, gradient_steps=1, polyak=0.99,
                             eps_decay_steps=5000, eps_end=0.02, num_test_episodes=5)


@pytest.mark.learning
def test_double_dueling_n_step_dqn_learns_cartpole(tmp_path):
    start = time.time()
    dqn.dqn(lambda: gym.make("CartPole-v1"), seed=0, double=True, dueling=True, n_step=3,
            logger_kwargs=dict(output_dir=str(tmp_path)), **CARTPOLE_RAINBOW_LIKE)
    returns = greedy_returns(tmp_path)
    print("Double+dueling+3-step DQN CartPole AverageTestEpRet per epoch:", [round(r) for r in returns],
          "in %.0f s" % (time.time() - start))
    assert returns[0] < 200
    assert returns[-1] >= 475, "the greedy policy ends the run balancing (nearly) all 500 steps"
