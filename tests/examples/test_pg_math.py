"""The two policy-gradient programs of the book (spinup_lite.examples.pg_math) and the toy MDP of the proofs:
the weights, the loss, learning on CartPole-v1, and one-line errors on the command line."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import torch

from spinup_lite.examples.pg_math import rtg_pg, simple_pg
from spinup_lite.examples.pg_math.toy_mdp import ToyMDP
from spinup_lite.utils.errors import UserError

RANDOM_POLICY_RETURN = 22  # CartPole-v1 under uniformly random actions: about 22 steps per episode


def test_weights():
    rewards = [1.0, 2.0, 3.0]
    np.testing.assert_allclose(simple_pg.episode_return(rewards), [6.0, 6.0, 6.0])
    np.testing.assert_allclose(rtg_pg.reward_to_go(rewards), [6.0, 5.0, 3.0])
    rewards = np.random.default_rng(0).normal(size=50)
    np.testing.assert_allclose(rtg_pg.reward_to_go(rewards), np.cumsum(rewards[::-1])[::-1])
    assert rtg_pg.reward_to_go([]).shape == (0,)


def test_loss_gradient_is_the_policy_gradient_estimate():
    """-grad(loss) equals mean_t grad log pi(a_t|s_t) * w_t, computed here parameter by parameter."""
    torch.manual_seed(0)
    net = simple_pg.mlp([4, 8, 3])
    obs, act, weights = torch.randn(20, 4), torch.randint(0, 3, (20,)), torch.randn(20)
    loss = simple_pg.compute_loss(net, obs, act, weights)
    grads = torch.autograd.grad(loss, list(net.parameters()))
    expected = [torch.zeros_like(p) for p in net.parameters()]
    for i in range(20):
        logp = torch.log_softmax(net(obs[i]), dim=-1)[act[i]]
        for total, g in zip(expected, torch.autograd.grad(logp, list(net.parameters()))):
            total += g * weights[i] / 20
    for g, e in zip(grads, expected):
        torch.testing.assert_close(-g, e)


def test_sample_action_follows_the_policy():
    torch.manual_seed(0)
    net = simple_pg.mlp([4, 3])
    obs = np.ones(4, dtype=np.float32)
    counts = np.bincount([simple_pg.sample_action(net, obs) for _ in range(6000)], minlength=3) / 6000
    probs = simple_pg.get_policy(net, torch.as_tensor(obs)).probs.detach().numpy()
    np.testing.assert_allclose(counts, probs, atol=0.03)


def test_runs_are_reproducible():
    first = simple_pg.train(epochs=2, batch_size=300, seed=3, verbose=False)[1]
    second = simple_pg.train(epochs=2, batch_size=300, seed=3, verbose=False)[1]
    assert first == second
    assert all(epoch["episodes"] * epoch["mean_length"] >= 300 for epoch in first)


@pytest.mark.learning
@pytest.mark.parametrize("program", [simple_pg, rtg_pg], ids=["simple_pg", "rtg_pg"])
def test_learns_cartpole(program):
    """15 updates of 2000 steps (about 3 s): the mean return of the last 3 epochs is more than twice a
    random policy's."""
    _, history = program.train(env_name="CartPole-v1", epochs=15, batch_size=2000, seed=0, verbose=False)
    first, last = history[0]["mean_return"], np.mean([epoch["mean_return"] for epoch in history[-3:]])
    assert first < 1.5 * RANDOM_POLICY_RETURN, "the untrained policy should be close to random"
    assert last > 2 * RANDOM_POLICY_RETURN, "mean return went only from %.1f to %.1f" % (first, last)


@pytest.mark.parametrize("argv, message", [
    (["--env", "Pendulum-v1"], "Pendulum-v1 has a Box action space, but this program's categorical policy needs "
                               "discrete actions"),
    (["--env", "Cartpole-v1"], "unknown environment 'Cartpole-v1'; did you mean CartPole-v1"),
    (["--env", "FrozenLake-v1"], "FrozenLake-v1 has Discrete(16) observations"),
    (["--lr", "0"], "lr must be a positive number, got 0.0"),
    (["--lr", "fast"], "argument --lr: invalid float value: 'fast'"),
    (["--epochs", "-3"], "epochs must be a positive integer, got -3"),
    (["--batch_size", "0"], "batch_size must be a positive integer, got 0"),
    (["--hidden", "32", "0"], "each hidden layer size must be a positive integer, got 0"),
    (["--hiden", "32"], "unrecognized arguments: --hiden 32"),
])
@pytest.mark.parametrize("program", [simple_pg, rtg_pg], ids=["simple_pg", "rtg_pg"])
def test_command_line_errors_are_one_line(program, argv, message, capsys):
    assert program.main(argv) == 2
    captured = capsys.readouterr()
    name = program.__name__.rsplit(".", 1)[1]
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(name + ": error: "), captured.err
    assert message in lines[0]


def test_train_raises_user_errors_from_python():
    with pytest.raises(UserError, match="Box action space"):
        rtg_pg.train(env_name="MountainCarContinuous-v0", epochs=1)
    with pytest.raises(UserError, match="hidden_sizes needs at least one layer"):
        simple_pg.train(hidden_sizes=(), epochs=1)


@pytest.mark.parametrize("module", ["simple_pg", "rtg_pg"])
def test_runs_as_a_module(module):
    done = subprocess.run([sys.executable, "-m", "spinup_lite.examples.pg_math." + module, "--env", "CartPole-v1",
                           "--epochs", "2", "--batch_size", "200", "--hidden", "16"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert [line.split()[1] for line in lines] == ["1", "2"] and "return:" in lines[0]


def test_toy_mdp_is_exact():
    """The exact J and Q agree with each other and with Monte Carlo."""
    mdp = ToyMDP(n_states=3, n_actions=2, horizon=4, seed=0)
    theta = mdp.random_policy_parameters()
    J = mdp.expected_return(theta)
    q0 = mdp.q_values(theta)[0]
    torch.testing.assert_close((mdp.rho0[:, None] * mdp.policy(theta) * q0).sum(), J)
    states, actions, rewards = mdp.sample(theta, 100_000)
    assert abs(rewards.sum(dim=1).mean().item() - J.item()) < 4 * rewards.sum(dim=1).std().item() / 100_000 ** 0.5
    exact = torch.autograd.grad(J, theta)[0]
    logp = mdp.log_prob(theta, states, actions)
    estimate = torch.autograd.grad((logp.sum(dim=1) * rewards.sum(dim=1)).mean(), theta)[0]
    assert torch.linalg.norm(estimate - exact) < 0.1 * torch.linalg.norm(exact)
