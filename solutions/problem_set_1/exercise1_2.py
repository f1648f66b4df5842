"""Reference solution of exercise 1.2: a diagonal Gaussian policy (and a value function) for PPO.

Grade it like a submission::

    python -m spinup_lite.grade exercises/problem_set_1/exercise1_2.py                  # everything (minutes)
    python -m spinup_lite.grade exercises/problem_set_1/exercise1_2.py --skip-training  # quick checks only

The grader first checks the networks' interface on random inputs, then trains ``ExerciseActorCritic`` with
``spinup_lite.ppo`` on InvertedPendulum-v5 for 20 epochs of 4000 steps. It passes if the mean AverageEpRet of
the last 5 epochs is above 500, or if some epoch reaches the maximum, 1000. Running this file
(``python exercises/problem_set_1/exercise1_2.py``) does the same as the first command.
"""
import torch
import torch.nn as nn
from torch.distributions import Normal

EXERCISE = "1.2"


def mlp(sizes, activation, output_activation=nn.Identity):
    """Fully connected layers ``sizes[0] -> ... -> sizes[-1]`` with ``activation`` between hidden layers."""
    layers = []
    for i in range(len(sizes) - 1):
        act = activation if i < len(sizes) - 2 else output_activation
        layers += [nn.Linear(sizes[i], sizes[i + 1]), act()]
    return nn.Sequential(*layers)


class DiagonalGaussianActor(nn.Module):
    """A policy ``pi(a|s) = N(mu(s), diag(exp(log_std))^2)``: an MLP gives the mean; ``log_std`` is a
    free parameter vector that does not depend on the state."""

    def __init__(self, obs_dim, act_dim, hidden_sizes, activation):
        super().__init__()
        self.mu_net = mlp([obs_dim] + list(hidden_sizes) + [act_dim], activation)
        # A parameter, not a plain tensor: it must be in .parameters() so that the optimizer trains it.
        # exp(-0.5) ~ 0.61 is a moderate amount of exploration to start with.
        self.log_std = nn.Parameter(torch.full((act_dim,), -0.5))

    def distribution(self, obs):
        """The action distribution for ``obs`` ``[B, obs_dim]``: a torch ``Normal`` with mean and stddev
        ``[B, act_dim]``."""
        # The [act_dim] standard deviation broadcasts against the [B, act_dim] mean: same std for every state.
        return Normal(self.mu_net(obs), torch.exp(self.log_std))

    def log_prob(self, pi, act):
        """Log-probability ``[B]`` of whole actions ``act`` ``[B, act_dim]`` under the distribution ``pi``."""
        # Independent dimensions: the log-density of the whole action is the sum over the last axis.
        return pi.log_prob(act).sum(dim=-1)

    def forward(self, obs, act=None):
        """``(pi, logp_a)``: the distribution for ``obs`` and the log-probability ``[B]`` of ``act`` (or None)."""
        pi = self.distribution(obs)
        return pi, (None if act is None else self.log_prob(pi, act))


class ValueCritic(nn.Module):
    """The value function V(s) as an MLP with one output."""

    def __init__(self, obs_dim, hidden_sizes, activation):
        super().__init__()
        self.v_net = mlp([obs_dim] + list(hidden_sizes) + [1], activation)

    def forward(self, obs):
        """``obs`` ``[B, obs_dim]`` -> values of shape ``[B]`` (not ``[B, 1]``!)."""
        # squeeze(-1): a [B, 1] value would broadcast against [B] returns in the loss (see exercise 2.2).
        return self.v_net(obs).squeeze(-1)


class ExerciseActorCritic(nn.Module):
    """What ``spinup_lite.ppo(actor_critic=ExerciseActorCritic)`` builds: ``pi``, ``v``, ``step`` and ``act``."""

    def __init__(self, observation_space, action_space, hidden_sizes=(64, 64), activation=nn.Tanh):
        super().__init__()
        obs_dim, act_dim = observation_space.shape[0], action_space.shape[0]
        self.pi = DiagonalGaussianActor(obs_dim, act_dim, hidden_sizes, activation)
        self.v = ValueCritic(obs_dim, hidden_sizes, activation)

    def step(self, obs):
        """Sample an action for ``obs`` ``[obs_dim]``; return numpy ``(action [act_dim], V(obs), logp)``."""
        with torch.no_grad():
            pi = self.pi.distribution(obs)
            a = pi.sample()
            return a.numpy(), self.v(obs).numpy(), self.pi.log_prob(pi, a).numpy()

    def act(self, obs, deterministic=False):
        """The action for ``obs``: a sample, or the mean with ``deterministic=True`` (numpy)."""
        with torch.no_grad():
            pi = self.pi.distribution(obs)
            return (pi.mean if deterministic else pi.sample()).numpy()


if __name__ == "__main__":
    import sys

    from spinup_lite.grade.__main__ import main
    raise SystemExit(main([__file__] + sys.argv[1:]))
