"""TD3: clipped double-Q target with target policy smoothing on a hand-made batch, delayed updates, and a
short learning run."""
import time

import gymnasium as gym
import pytest
import torch

from spinup_lite.algos.td3 import core, td3
from spinup_lite.utils.errors import UserError

torch.set_num_threads(1)

GAMMA = 0.9


class HandMadeActorCritic:
    def __init__(self, pi, q1, q2):
        self.pi, self.q1, self.q2 = pi, q1, q2


def hand_made_batch():
    return dict(obs=torch.tensor([[1.0], [2.0], [3.0]]),
                act=torch.tensor([[0.5], [-0.5], [0.0]]),
                rew=torch.tensor([1.0, 0.0, 2.0]),
                obs2=torch.tensor([[0.0], [2.0], [-1.0]]),
                done=torch.tensor([0.0, 0.0, 1.0]))


def zero_pi(obs):
    return torch.zeros(obs.shape[0], 1)


# Target Q-functions that depend on the action only through a^2, so the sign of the (clipped) noise does
# not matter: with |noise| = noise_clip exactly, the target is known in advance.
def target_q1(obs, act):                # s + a^2
    return obs[:, 0] + act[:, 0] ** 2


def target_q2(obs, act):                # 1 - s + a^2
    return 1 - obs[:, 0] + act[:, 0] ** 2


def main_q1(obs, act):
    return obs[:, 0] + act[:, 0]


def main_q2(obs, act):
    return 2 * obs[:, 0]


def expected_loss(a2_squared):
    # min(Q1_targ, Q2_targ)(s', a'):  row 0 (s'=0): min(0, 1) = 0;  row 1 (s'=2): min(2, -1) = -1;
    # row 2 (s'=-1): min(-1, 2) = -1 — plus a'^2 in every row. The min picks Q1, Q2, Q1.
    q_min = [0 + a2_squared, -1 + a2_squared, -1 + a2_squared]
    y = [1 + GAMMA * q_min[0], 0 + GAMMA * q_min[1], 2.0]          # row 2 is terminal
    q1, q2 = [1.5, 1.5, 3.0], [2.0, 4.0, 6.0]
    return sum((a - b) ** 2 for a, b in zip(q1, y)) / 3 + sum((a - b) ** 2 for a, b in zip(q2, y)) / 3


def test_target_is_the_min_of_two_target_q_functions():
    ac = HandMadeActorCritic(None, main_q1, main_q2)
    ac_targ = HandMadeActorCritic(zero_pi, target_q1, target_q2)
    loss, info = td3.compute_loss_q(ac, ac_targ, hand_made_batch(), GAMMA, target_noise=0.0, noise_clip=0.5,
                                    act_limit=1.0)
    assert loss.item() == pytest.approx(expected_loss(0.0), rel=1e-6)
    assert info["Q1Vals"].tolist() == [1.5, 1.5, 3.0] and info["Q2Vals"].tolist() == [2.0, 4.0, 6.0]


def test_target_uses_clipped_smoothing_noise():
    # Noise with a huge standard deviation is always clipped, so |a'| = noise_clip = 0.3 exactly.
    ac = HandMadeActorCritic(None, main_q1, main_q2)
    ac_targ = HandMadeActorCritic(zero_pi, target_q1, target_q2)
    torch.manual_seed(0)
    loss, _ = td3.compute_loss_q(ac, ac_targ, hand_made_batch(), GAMMA, target_noise=1e4, noise_clip=0.3,
                                 act_limit=1.0)
    assert loss.item() == pytest.approx(expected_loss(0.3 ** 2), rel=1e-5)
    assert loss.item() != pytest.approx(expected_loss(0.0), rel=1e-3)


def test_target_action_noise_is_clipped_then_the_action_is_clipped_to_the_bounds():
    torch.manual_seed(0)
    mu = torch.tensor([[0.8], [0.0]]).repeat(500, 1)
    act = td3.target_policy_action(lambda obs: mu, None, target_noise=1.0, noise_clip=0.5, act_limit=1.0)
    assert act.max() <= 1.0 and act.min() >= -0.5
    assert ((act - mu).abs() <= 0.5 + 1e-6).all()
    assert (act == 1.0).any(), "0.8 + noise above 0.2 must be clipped to the bound 1"
    assert (act[1::2] == 0.5).any() and (act[1::2] == -0.5).any(), "noise beyond 0.5 must be clipped"


def test_a_q_function_of_shape_batch_by_1_is_refused():
    # Unchecked, [B, 1] - [B] would broadcast to [B, B] and give a wrong loss without any error.
    ac_targ = HandMadeActorCritic(zero_pi, target_q1, target_q2)
    bugged = HandMadeActorCritic(None, lambda o, a: main_q1(o, a).unsqueeze(-1), main_q2)
    with pytest.raises(UserError, match=r"^q1 has shape \[3, 1\] but the loss needs \[3\]"):
        td3.compute_loss_q(bugged, ac_targ, hand_made_batch(), GAMMA, 0.0, 0.5, 1.0)


def test_pi_loss_follows_q1():
    ac = HandMadeActorCritic(lambda obs: 0.1 * obs, main_q1, main_q2)
    # Q1(s, 0.1 s) = 1.1 s for s = 1, 2, 3.
    assert td3.compute_loss_pi(ac, hand_made_batch()).item() == pytest.approx(-1.1 * 2)


def test_two_q_networks_with_batch_shapes():
    env = gym.make("Pendulum-v1")
    ac = core.MLPActorCritic(env.observation_space, env.action_space, hidden_sizes=(8,))
    obs, act = torch.randn(4, 3), torch.randn(4, 1)
    assert ac.q1(obs, act).shape == ac.q2(obs, act).shape == (4,)
    assert not torch.equal(ac.q1(obs, act), ac.q2(obs, act)), "two independently initialised critics"


@pytest.mark.learning
def test_td3_learns_pendulum(tmp_path):
    start = time.time()
    td3.td3(lambda: gym.make("Pendulum-v1"), ac_kwargs=dict(hidden_sizes=(64, 64)), seed=0,
            steps_per_epoch=1000, epochs=9, start_steps=1000, num_test_episodes=5,
            logger_kwargs=dict(output_dir=str(tmp_path)))
    with open(tmp_path / "progress.txt") as f:
        header, *rows = [line.rstrip("\n").split("\t") for line in f]
    test_returns = [float(row[header.index("AverageTestEpRet")]) for row in rows]
    print("TD3 Pendulum AverageTestEpRet per epoch:", [round(r) for r in test_returns],
          "in %.0f s" % (time.time() - start))
    assert test_returns[0] < -900
    # Judged on the last two epochs: a single test episode that fails to swing up costs ~1000 / 5 = 200.
    assert sum(test_returns[-2:]) / 2 > -400
