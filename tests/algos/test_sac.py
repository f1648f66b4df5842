"""SAC: the entropy-regularised target on a hand-made batch, the tanh log-probability correction, automatic
entropy tuning, and a short learning run."""
import math
import time

import gymnasium as gym
import numpy as np
import pytest
import torch

from spinup_lite.algos.sac import core, sac
from spinup_lite.utils.errors import UserError

torch.set_num_threads(1)

GAMMA, ALPHA = 0.9, 0.2


class HandMadeActorCritic:
    def __init__(self, pi=None, q1=None, q2=None):
        self.pi, self.q1, self.q2 = pi, q1, q2


def hand_made_batch():
    return dict(obs=torch.tensor([[1.0], [2.0], [3.0]]),
                act=torch.tensor([[0.5], [-0.5], [0.0]]),
                rew=torch.tensor([1.0, 0.0, 2.0]),
                obs2=torch.tensor([[0.0], [2.0], [-1.0]]),
                done=torch.tensor([0.0, 0.0, 1.0]))


def fixed_policy(obs):
    """a'(s) = s / 4 with log pi(a'|s) = -s (a known 'sample' and its log-probability)."""
    return 0.25 * obs, -obs[:, 0]


def main_q1(obs, act):
    return obs[:, 0] + act[:, 0]


def main_q2(obs, act):
    return 2 * obs[:, 0]


def target_q1(obs, act):
    return obs[:, 0] + 4 * act[:, 0]    # = 2 s at a' = s / 4


def target_q2(obs, act):
    return 1 - obs[:, 0] + 0 * act[:, 0]


def expected_q_loss(alpha):
    # s' = 0, 2, -1.  Q1_targ = 2 s' = 0, 4, -2;  Q2_targ = 1 - s' = 1, -1, 2;  min = 0, -1, -2.
    # -alpha log pi(a'|s') = alpha s' = 0, 2 alpha, -alpha.
    soft_v = [0.0, -1 + 2 * alpha, -2 - alpha]
    y = [1 + GAMMA * soft_v[0], 0 + GAMMA * soft_v[1], 2.0]      # row 2 is terminal
    q1, q2 = [1.5, 1.5, 3.0], [2.0, 4.0, 6.0]
    return sum((a - b) ** 2 for a, b in zip(q1, y)) / 3 + sum((a - b) ** 2 for a, b in zip(q2, y)) / 3


def test_target_subtracts_alpha_times_log_pi_of_the_current_policy_at_s2():
    ac = HandMadeActorCritic(fixed_policy, main_q1, main_q2)
    ac_targ = HandMadeActorCritic(None, target_q1, target_q2)   # SAC has no target policy
    loss, info = sac.compute_loss_q(ac, ac_targ, hand_made_batch(), GAMMA, ALPHA)
    assert loss.item() == pytest.approx(expected_q_loss(ALPHA), rel=1e-6)
    assert loss.item() != pytest.approx(expected_q_loss(0.0), rel=1e-3), "alpha must matter"
    assert info["Q1Vals"].shape == info["Q2Vals"].shape == (3,)
    # alpha may also be a 0-d tensor (what automatic tuning passes).
    loss_t, _ = sac.compute_loss_q(ac, ac_targ, hand_made_batch(), GAMMA, torch.tensor(ALPHA))
    assert loss_t.item() == pytest.approx(loss.item(), rel=1e-6)


def test_a_log_prob_or_q_of_shape_batch_by_1_is_refused():
    # Unchecked, [B, 1] against [B] would broadcast to [B, B] and give a wrong loss without any error.
    def bugged_policy(obs):
        act, logp = fixed_policy(obs)
        return act, logp.unsqueeze(-1)
    ac = HandMadeActorCritic(bugged_policy, main_q1, main_q2)
    with pytest.raises(UserError, match=r"^logp_act2 has shape \[3, 1\] but the loss needs \[3\]"):
        sac.compute_loss_q(ac, HandMadeActorCritic(None, target_q1, target_q2), hand_made_batch(), GAMMA, ALPHA)
    with pytest.raises(UserError, match=r"^logp has shape \[3, 1\]"):
        sac.compute_loss_pi(ac, hand_made_batch(), ALPHA)
    bugged_q2 = HandMadeActorCritic(fixed_policy, main_q1, lambda obs, act: main_q2(obs, act).unsqueeze(-1))
    # (torch.min of [B] and [B, 1] has already broadcast to [B, B] here.)
    with pytest.raises(UserError, match=r"^q_pi has shape \[3, 3\]"):
        sac.compute_loss_pi(bugged_q2, hand_made_batch(), ALPHA)


def test_pi_loss_is_alpha_log_pi_minus_min_q():
    ac = HandMadeActorCritic(fixed_policy, main_q1, main_q2)
    loss, logp = sac.compute_loss_pi(ac, hand_made_batch(), ALPHA)
    # s = 1, 2, 3; a = s/4; Q1 = 1.25 s, Q2 = 2 s, min = 1.25 s; alpha log pi = -0.2 s.
    assert loss.item() == pytest.approx(np.mean([-0.2 * s - 1.25 * s for s in (1, 2, 3)]))
    assert logp.tolist() == [-1.0, -2.0, -3.0]


def reference_logp(mu, std, u):
    """log-density of tanh(u) by the change of variables, with the tanh derivative taken numerically."""
    u64 = u.double()
    h = 1e-5
    dtanh = (torch.tanh(u64 + h) - torch.tanh(u64 - h)) / (2 * h)
    gaussian = torch.distributions.Normal(mu.double(), std.double()).log_prob(u64)
    return (gaussian - torch.log(dtanh)).sum(-1)


def test_squashed_gaussian_log_prob_matches_a_numerical_change_of_variables():
    torch.manual_seed(0)
    actor = core.SquashedGaussianMLPActor(obs_dim=3, act_dim=2, hidden_sizes=(16,), activation=torch.nn.Tanh,
                                          act_limit=np.ones(2))
    obs = torch.randn(50, 3)
    hidden = actor.net(obs)
    mu = actor.mu_layer(hidden)
    std = torch.exp(torch.clamp(actor.log_std_layer(hidden), core.LOG_STD_MIN, core.LOG_STD_MAX))

    torch.manual_seed(1)
    act, logp = actor(obs)
    torch.manual_seed(1)
    u = mu + std * torch.randn_like(mu)       # the same draw the actor made
    torch.testing.assert_close(act, torch.tanh(u))
    torch.testing.assert_close(logp.double(), reference_logp(mu, std, u), atol=1e-3, rtol=1e-4)

    act_det, logp_det = actor(obs, deterministic=True)
    torch.testing.assert_close(act_det, torch.tanh(mu))
    torch.testing.assert_close(logp_det.double(), reference_logp(mu, std, mu), atol=1e-3, rtol=1e-4)


def test_tanh_correction_is_finite_where_the_naive_formula_is_not():
    u = torch.tensor([0.0, 1.0, -3.0, 12.0, -40.0])
    stable = core.tanh_log_det_jacobian(u)
    naive = torch.log(1 - torch.tanh(u) ** 2)
    assert torch.isfinite(stable).all()
    assert not torch.isfinite(naive[3:]).any()         # tanh(12) rounds to 1 in float32
    torch.testing.assert_close(stable[:3], naive[:3], atol=1e-5, rtol=1e-4)
    # For large |u|, log(1 - tanh(u)^2) ~ log 4 - 2|u|.
    torch.testing.assert_close(stable[3:], math.log(4) - 2 * u[3:].abs(), atol=1e-4, rtol=1e-6)


def test_log_std_is_clamped_and_actions_respect_the_bounds():
    torch.manual_seed(0)
    actor = core.SquashedGaussianMLPActor(3, 1, (8,), torch.nn.ReLU, act_limit=np.array([2.0]))
    with torch.no_grad():
        actor.log_std_layer.bias.fill_(50.0)        # would be std = e^50 without the clamp
    act, logp = actor(torch.randn(200, 3))
    assert act.abs().max() <= 2.0 and torch.isfinite(logp).all()


def test_act_deterministic_is_the_squashed_mean():
    env = gym.make("Pendulum-v1")
    ac = core.MLPActorCritic(env.observation_space, env.action_space, hidden_sizes=(8,))
    obs = torch.randn(4, 3)
    mean = 2.0 * torch.tanh(ac.pi.mu_layer(ac.pi.net(obs)))
    np.testing.assert_allclose(ac.act(obs, deterministic=True), mean.detach().numpy(), rtol=1e-6)
    assert not np.allclose(ac.act(obs), ac.act(obs)), "without deterministic, actions are sampled"


@pytest.mark.learning
def test_sac_learns_pendulum_with_automatic_alpha(tmp_path):
    start = time.time()
    sac.sac(lambda: gym.make("Pendulum-v1"), ac_kwargs=dict(hidden_sizes=(64, 64)), seed=0,
            steps_per_epoch=1000, epochs=8, start_steps=1000, num_test_episodes=5, alpha="auto",
            logger_kwargs=dict(output_dir=str(tmp_path)))
    with open(tmp_path / "progress.txt") as f:
        header, *rows = [line.rstrip("\n").split("\t") for line in f]
    test_returns = [float(row[header.index("AverageTestEpRet")]) for row in rows]
    alphas = [float(row[header.index("Alpha")]) for row in rows[1:]]
    print("SAC Pendulum AverageTestEpRet per epoch:", [round(r) for r in test_returns],
          "Alpha:", [round(a, 3) for a in alphas], "in %.0f s" % (time.time() - start))
    assert test_returns[0] < -900
    # Judged on the last two epochs: a single test episode that fails to swing up costs ~1000 / 5 = 200.
    assert sum(test_returns[-2:]) / 2 > -400
    assert alphas[-1] < alphas[0] < 1.0, "alpha starts at 1 and is tuned down as the policy sharpens"
