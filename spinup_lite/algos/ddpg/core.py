"""Networks for DDPG: a deterministic actor and a Q-function, both multi-layer perceptrons.

TD3 and SAC reuse :func:`mlp`, :class:`MLPActor` and :class:`MLPQFunction` from here.
"""
import numpy as np
import torch
import torch.nn as nn

from spinup_lite.debug import bugs


def mlp(sizes, activation, output_activation=nn.Identity):
    """A stack of linear layers: ``sizes = [in, h1, ..., out]``, ``activation`` between hidden layers."""
    layers = []
    for j in range(len(sizes) - 1):
        act = activation if j < len(sizes) - 2 else output_activation
        layers += [nn.Linear(sizes[j], sizes[j + 1]), act()]
    return nn.Sequential(*layers)


class MLPActor(nn.Module):
    """Deterministic policy mu(s): an MLP whose tanh output is scaled to the action bounds ``[-limit, limit]``."""

    def __init__(self, obs_dim, act_dim, hidden_sizes, activation, act_limit):
        """
        Args:
            obs_dim (int), act_dim (int): input and output sizes.
            hidden_sizes (sequence of int), activation (nn.Module class): the hidden layers.
            act_limit (array [act_dim]): the action space's ``high`` (its ``low`` is ``-high``).
        """
        super().__init__()
        self.pi = mlp([obs_dim] + list(hidden_sizes) + [act_dim], activation, nn.Tanh)
        # Not persistent: it is rebuilt from the action space, so saved weights stay pure network weights.
        self.register_buffer("act_limit", torch.as_tensor(np.asarray(act_limit), dtype=torch.float32),
                             persistent=False)

    def forward(self, obs):
        """``obs`` [batch, obs_dim] (or [obs_dim]) -> actions [batch, act_dim] (or [act_dim])."""
        return self.act_limit * self.pi(obs)


class MLPQFunction(nn.Module):
    """Action-value function Q(s, a): an MLP on the concatenation of observation and action."""

    def __init__(self, obs_dim, act_dim, hidden_sizes, activation):
        super().__init__()
        self.q = mlp([obs_dim + act_dim] + list(hidden_sizes) + [1], activation)

    def forward(self, obs, act):
        """``obs`` [batch, obs_dim], ``act`` [batch, act_dim] -> Q-values of shape [batch].

        The last dimension (of size 1) is squeezed away. Keeping it, [batch, 1], would silently broadcast
        against a [batch] target into a [batch, batch] matrix in the loss: the bug of Spinning Up's
        exercise 2.2.
        """
        q = self.q(torch.cat([obs, act], dim=-1))
        return q if bugs.on("q_not_squeezed") else q.squeeze(-1)   # debugging atlas: off by default


class MLPActorCritic(nn.Module):
    """DDPG's actor-critic: ``pi`` (deterministic actor) and ``q`` (critic)."""

    def __init__(self, observation_space, action_space, hidden_sizes=(400, 300), activation=nn.ReLU):
        """
        Args:
            observation_space (gymnasium.spaces.Box): 1-D observations.
            action_space (gymnasium.spaces.Box): actions with symmetric bounds ``[-high, high]``.
            hidden_sizes (sequence of int): hidden layer widths of both networks.
            activation (nn.Module class): activation of the hidden layers.
        """
        super().__init__()
        obs_dim, act_dim = observation_space.shape[0], action_space.shape[0]
        self.pi = MLPActor(obs_dim, act_dim, hidden_sizes, activation, action_space.high)
        self.q = MLPQFunction(obs_dim, act_dim, hidden_sizes, activation)

    def act(self, obs, deterministic=False):
        """The policy's action(s) for float32 ``obs`` [obs_dim] or [batch, obs_dim], as a numpy array.

        DDPG's policy is deterministic, so ``deterministic`` changes nothing; exploration noise is added by
        the training loop, not here.
        """
        with torch.no_grad():
            return self.pi(obs).numpy()
