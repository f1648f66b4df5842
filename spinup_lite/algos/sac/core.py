"""Networks for SAC: a tanh-squashed Gaussian policy and two Q-functions (DDPG's, reused).

The policy samples ``u = mu(s) + sigma(s) * eps`` with ``eps ~ N(0, I)`` (the reparameterisation trick:
the sample is a differentiable function of the network's outputs) and acts ``a = limit * tanh(u)``.
"""
import math

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from spinup_lite.algos.ddpg.core import MLPQFunction, mlp
from spinup_lite.debug import bugs

LOG_STD_MIN, LOG_STD_MAX = -20, 2   # keeps sigma in [2e-9, 7.4]: no overflow, no vanishing density
_HALF_LOG_2PI = 0.5 * math.log(2 * math.pi)


def tanh_log_det_jacobian(u):
    """``log(1 - tanh(u)^2)`` element-wise, written as ``2 * (log 2 - u - softplus(-2u))``.

    Both are equal mathematically; the second form never takes the log of a number that has rounded to 0,
    so it stays finite for large ``|u|``, where ``tanh(u)`` is exactly 1 in float32.
    """
    return 2 * (math.log(2) - u - F.softplus(-2 * u))


class SquashedGaussianMLPActor(nn.Module):
    """Stochastic policy: a diagonal Gaussian over ``u`` whose sample is squashed by tanh into the bounds."""

    def __init__(self, obs_dim, act_dim, hidden_sizes, activation, act_limit):
        """
        Args:
            obs_dim (int), act_dim (int): input and output sizes.
            hidden_sizes (sequence of int), activation (nn.Module class): the shared hidden layers.
            act_limit (array [act_dim]): the action space's ``high`` (its ``low`` is ``-high``).
        """
        super().__init__()
        self.net = mlp([obs_dim] + list(hidden_sizes), activation, activation)
        self.mu_layer = nn.Linear(hidden_sizes[-1], act_dim)
        self.log_std_layer = nn.Linear(hidden_sizes[-1], act_dim)
        self.register_buffer("act_limit", torch.as_tensor(np.asarray(act_limit), dtype=torch.float32),
                             persistent=False)

    def forward(self, obs, deterministic=False, with_logprob=True):
        """Sample an action (or take the mean) and its log-probability.

        Args:
            obs (tensor [B, obs_dim] or [obs_dim]): observations.
            deterministic (bool): use ``u = mu`` (the mean; SAC's test-time action) instead of sampling.
            with_logprob (bool): also compute the log-probability (skip it when only acting).

        Returns:
            ``(action [B, act_dim], logp [B] or None)``. ``logp`` is the log-density of ``tanh(u)`` (before
            scaling by ``act_limit``; the scaling only shifts it by a constant): the Gaussian log-density of
            ``u`` minus the log-determinant of the tanh Jacobian (change of variables).
        """
        hidden = self.net(obs)
        mu = self.mu_layer(hidden)
        log_std = self.log_std_layer(hidden)
        log_std = log_std if bugs.on("log_std_unclamped") else torch.clamp(log_std, LOG_STD_MIN, LOG_STD_MAX)
        std = torch.exp(log_std)

        eps = torch.zeros_like(mu) if deterministic else torch.randn_like(mu)
        u = mu + std * eps   # reparameterised: gradients flow through mu and std

        logp = None
        if with_logprob:
            # log N(u; mu, std) with (u - mu) / std = eps, summed over action dimensions.
            gaussian_logp = (-0.5 * eps ** 2 - log_std - _HALF_LOG_2PI).sum(-1)
            logp = gaussian_logp - tanh_log_det_jacobian(u).sum(-1)

        return self.act_limit * torch.tanh(u), logp


class MLPActorCritic(nn.Module):
    """SAC's actor-critic: ``pi`` (squashed Gaussian policy) and two critics ``q1`` and ``q2``."""

    def __init__(self, observation_space, action_space, hidden_sizes=(400, 300), activation=nn.ReLU):
        """
        Args:
            observation_space (gymnasium.spaces.Box): 1-D observations.
            action_space (gymnasium.spaces.Box): actions with symmetric bounds ``[-high, high]``.
            hidden_sizes (sequence of int): hidden layer widths of all three networks.
            activation (nn.Module class): activation of the hidden layers.
        """
        super().__init__()
        obs_dim, act_dim = observation_space.shape[0], action_space.shape[0]
        self.pi = SquashedGaussianMLPActor(obs_dim, act_dim, hidden_sizes, activation, action_space.high)
        self.q1 = MLPQFunction(obs_dim, act_dim, hidden_sizes, activation)
        self.q2 = MLPQFunction(obs_dim, act_dim, hidden_sizes, activation)

    def act(self, obs, deterministic=False):
        """Action(s) for float32 ``obs`` [obs_dim] or [batch, obs_dim] as a numpy array: a sample from the
        policy, or with ``deterministic=True`` the squashed mean ``limit * tanh(mu(s))``."""
        with torch.no_grad():
            action, _ = self.pi(obs, deterministic, with_logprob=False)
            return action.numpy()
