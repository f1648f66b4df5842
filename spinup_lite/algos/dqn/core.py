"""The network of DQN: a Q-function ``Q(s, .)`` that outputs one value per discrete action.

Unlike DDPG's critic, which takes ``(s, a)`` and returns one number, a DQN network takes only the state and
returns the whole row ``[Q(s, 0), ..., Q(s, n-1)]``: the greedy action is an argmax over that row, and the
target ``max_a' Q(s', a')`` costs one forward pass.

With ``dueling=True`` (Wang et al. 2016) the last hidden layer feeds two heads, a state value ``V(s)`` and
advantages ``A(s, a)``, recombined as ``Q = V + A - mean_a A``. Subtracting the mean makes the split
identifiable (adding a constant to ``V`` and removing it from ``A`` would give the same Q otherwise).
"""
import numpy as np
import torch
import torch.nn as nn

from spinup_lite.algos.ddpg.core import mlp


class MLPQFunction(nn.Module):
    """Q-network for a ``Discrete`` action space: ``forward(obs [B, obs_dim]) -> q [B, n_actions]``.

    Its constructor takes exactly the spaces plus keyword arguments (the actor-critic interface of
    DESIGN.md), so ``load_actor_critic`` can rebuild it from ``model_info.json`` and ``test_policy`` can run
    it through :meth:`act`.
    """

    def __init__(self, observation_space, action_space, hidden_sizes=(256, 256), activation=nn.ReLU,
                 dueling=False):
        """
        Args:
            observation_space (gymnasium.spaces.Box): 1-D observations, ``obs_dim`` numbers.
            action_space (gymnasium.spaces.Discrete): ``n_actions`` actions numbered from 0.
            hidden_sizes (sequence of int): widths of the hidden layers (shared by both heads when dueling).
            activation (nn.Module class): activation after every hidden layer.
            dueling (bool): two heads, V(s) and A(s, a), instead of one linear layer to the Q-values.
        """
        super().__init__()
        obs_dim, self.n_actions = observation_space.shape[0], int(action_space.n)
        self.dueling = bool(dueling)
        if not self.dueling:
            self.q = mlp([obs_dim] + list(hidden_sizes) + [self.n_actions], activation)
        else:
            self.trunk = mlp([obs_dim] + list(hidden_sizes), activation, activation)
            self.value_head = nn.Linear(hidden_sizes[-1], 1)
            self.advantage_head = nn.Linear(hidden_sizes[-1], self.n_actions)

    def value_and_advantage(self, obs):
        """The dueling heads: ``(v [B], adv [B, n_actions])`` for ``obs`` [B, obs_dim] (needs ``dueling``)."""
        if not self.dueling:
            raise AttributeError("value_and_advantage needs a network built with dueling=True")
        hidden = self.trunk(obs)
        return self.value_head(hidden).squeeze(-1), self.advantage_head(hidden)

    def forward(self, obs):
        """Q-values ``[B, n_actions]`` for ``obs`` [B, obs_dim] (or ``[n_actions]`` for one ``[obs_dim]``)."""
        if not self.dueling:
            return self.q(obs)
        v, adv = self.value_and_advantage(obs)
        return v.unsqueeze(-1) + adv - adv.mean(-1, keepdim=True)

    def act(self, obs, epsilon=0.0, deterministic=False):
        """The epsilon-greedy action for float32 ``obs`` [obs_dim]: an int (for ``[B, obs_dim]``: an int64
        numpy array [B] of greedy actions, epsilon must then be 0).

        With probability ``epsilon`` a uniformly random action (numpy's global RNG, which the training
        function seeds and its checkpoints restore), otherwise ``argmax_a Q(obs, a)``. The network is not
        evaluated for a random action. ``deterministic`` is accepted for the interface every actor-critic
        shares (``test_policy`` passes it): with ``epsilon=0`` the action is greedy whatever its value.
        """
        if epsilon > 0:
            if obs.dim() != 1:
                raise ValueError("epsilon-greedy acting takes one observation [obs_dim], got %s"
                                 % (list(obs.shape),))
            if np.random.random() < epsilon:
                return int(np.random.randint(self.n_actions))
        with torch.no_grad():
            greedy = self.forward(obs).argmax(-1)
        return int(greedy) if greedy.dim() == 0 else greedy.numpy()
