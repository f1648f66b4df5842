"""Networks for TD3: DDPG's deterministic actor and *two* Q-functions (clipped double-Q learning).

The building blocks are DDPG's (:mod:`spinup_lite.algos.ddpg.core`); only the actor-critic differs.
"""
import torch
import torch.nn as nn

from spinup_lite.algos.ddpg.core import MLPActor, MLPQFunction


class MLPActorCritic(nn.Module):
    """TD3's actor-critic: ``pi`` (deterministic actor) and two critics ``q1`` and ``q2``."""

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
        self.pi = MLPActor(obs_dim, act_dim, hidden_sizes, activation, action_space.high)
        self.q1 = MLPQFunction(obs_dim, act_dim, hidden_sizes, activation)
        self.q2 = MLPQFunction(obs_dim, act_dim, hidden_sizes, activation)

    def act(self, obs, deterministic=False):
        """The policy's action(s) for float32 ``obs`` [obs_dim] or [batch, obs_dim], as a numpy array.

        The policy is deterministic, so ``deterministic`` changes nothing; exploration noise is added by the
        training loop.
        """
        with torch.no_grad():
            return self.pi(obs).numpy()
