"""DDPG: the Bellman target on a hand-made batch, the network shapes, and a short learning run."""
import time

import gymnasium as gym
import pytest
import torch

from spinup_lite.algos.ddpg import core, ddpg
from spinup_lite.utils.errors import UserError

torch.set_num_threads(1)

GAMMA = 0.9


class HandMadeActorCritic:
    """Stand-ins for the networks, with values one can work out on paper."""

    def __init__(self, pi, q):
        self.pi, self.q = pi, q


def hand_made_batch():
    return dict(obs=torch.tensor([[1.0, 0.0], [0.0, 2.0], [1.0, 1.0]]),
                act=torch.tensor([[0.5], [-1.0], [0.0]]),
                rew=torch.tensor([1.0, 2.0, -1.0]),
                obs2=torch.tensor([[2.0, 0.0], [1.0, 1.0], [0.0, 3.0]]),
                done=torch.tensor([0.0, 1.0, 0.0]))


def main_q(obs, act):                   # Q(s, a) = s0 + s1 + 2 a
    return obs.sum(-1) + 2 * act.sum(-1)


def target_pi(obs):                     # mu_targ(s) = s0 / 2
    return 0.5 * obs[:, :1]


def target_q(obs, act):                 # Q_targ(s, a) = 3 (s0 + s1) - a
    return 3 * obs.sum(-1) - act.sum(-1)


def test_q_loss_uses_reward_gamma_done_and_the_target_networks():
    ac, ac_targ = HandMadeActorCritic(None, main_q), HandMadeActorCritic(target_pi, target_q)
    loss, info = ddpg.compute_loss_q(ac, ac_targ, hand_made_batch(), GAMMA)

    # By hand. Q(s, a):           row 0: 1 + 1 = 2;  row 1: 2 - 2 = 0;  row 2: 2 + 0 = 2.
    # mu_targ(s'):                row 0: 1;  row 1: 0.5;  row 2: 0.
    # Q_targ(s', mu_targ(s')):    row 0: 6 - 1 = 5;  row 1: 6 - 0.5 = 5.5;  row 2: 9 - 0 = 9.
    # y = r + 0.9 (1 - d) Q_targ: row 0: 1 + 4.5 = 5.5;  row 1: 2 (terminal);  row 2: -1 + 8.1 = 7.1.
    q = [2.0, 0.0, 2.0]
    y = [5.5, 2.0, 7.1]
    expected = sum((qi - yi) ** 2 for qi, yi in zip(q, y)) / 3
    assert loss.item() == pytest.approx(expected, rel=1e-6)
    assert info["QVals"].shape == (3,)
    assert info["QVals"].tolist() == q


def test_a_q_function_of_shape_batch_by_1_is_refused():
    """The bug of the seed's exercise 2.2: without the squeeze, [B, 1] - [B] would broadcast to [B, B]."""
    ac_targ = HandMadeActorCritic(target_pi, target_q)
    bugged_q = HandMadeActorCritic(None, lambda obs, act: main_q(obs, act).unsqueeze(-1))
    with pytest.raises(UserError, match=r"^q has shape \[3, 1\] but the loss needs \[3\]"):
        ddpg.compute_loss_q(bugged_q, ac_targ, hand_made_batch(), GAMMA)
    bugged_targ = HandMadeActorCritic(target_pi, lambda obs, act: target_q(obs, act).unsqueeze(-1))
    with pytest.raises(UserError, match=r"^q_pi_targ has shape \[3, 1\]"):
        ddpg.compute_loss_q(HandMadeActorCritic(None, main_q), bugged_targ, hand_made_batch(), GAMMA)


def test_pi_loss_is_minus_mean_q_of_the_policy_action():
    ac = HandMadeActorCritic(target_pi, main_q)
    batch = hand_made_batch()
    # Q(s, s0 / 2): row 0: 1 + 1 = 2;  row 1: 2 + 0 = 2;  row 2: 2 + 1 = 3.
    assert ddpg.compute_loss_pi(ac, batch).item() == pytest.approx(-(2 + 2 + 3) / 3)


def test_real_networks_have_the_documented_shapes_and_bounds():
    env = gym.make("Pendulum-v1")
    ac = core.MLPActorCritic(env.observation_space, env.action_space, hidden_sizes=(8,))
    obs, act = torch.randn(5, 3) * 100, torch.randn(5, 1)
    assert ac.q(obs, act).shape == (5,)
    actions = ac.pi(obs)
    assert actions.shape == (5, 1) and actions.abs().max() <= 2.0
    assert ac.act(obs[0]).shape == (1,)
    assert [m.out_features for m in core.MLPActorCritic(env.observation_space, env.action_space).q.q
            if isinstance(m, torch.nn.Linear)] == [400, 300, 1]


@pytest.mark.learning
def test_ddpg_learns_pendulum(tmp_path):
    start = time.time()
    ddpg.ddpg(lambda: gym.make("Pendulum-v1"), ac_kwargs=dict(hidden_sizes=(64, 64)), seed=0,
              steps_per_epoch=1000, epochs=7, start_steps=1000, num_test_episodes=5,
              logger_kwargs=dict(output_dir=str(tmp_path)))
    with open(tmp_path / "progress.txt") as f:
        header, *rows = [line.rstrip("\n").split("\t") for line in f]
    test_returns = [float(row[header.index("AverageTestEpRet")]) for row in rows]
    print("DDPG Pendulum AverageTestEpRet per epoch:", [round(r) for r in test_returns],
          "in %.0f s" % (time.time() - start))
    # A random policy scores about -1200 to -1500; a swinging-up policy better than -400.
    assert test_returns[0] < -900
    # Judged on the last two epochs: a single test episode that fails to swing up costs ~1000 / 5 = 200.
    assert sum(test_returns[-2:]) / 2 > -400
