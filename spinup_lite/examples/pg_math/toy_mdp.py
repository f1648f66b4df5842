"""A tiny finite-horizon MDP with a tabular softmax policy, small enough to compute everything exactly.

The proof pages of the book use it to check policy-gradient identities numerically: the exact gradient of
J(theta) comes from autograd through an exact computation of J, and Monte Carlo estimates come from
many sampled trajectories. Everything is undiscounted, with T steps per episode (t = 0 .. T-1).

    mdp = ToyMDP(n_states=3, n_actions=2, horizon=4, seed=0)
    theta = mdp.random_policy_parameters()              # [n_states, n_actions] logits, requires_grad
    exact = torch.autograd.grad(mdp.expected_return(theta), theta)[0]
    states, actions, rewards = mdp.sample(theta, n=100_000)
"""

from __future__ import annotations

import numpy as np
import torch


class ToyMDP:
    """Random transition probabilities P[s, a, s'], rewards R[s, a], start distribution rho0[s].

    The reward of step t is R[s_t, a_t] (it does not depend on s_{t+1}, which keeps the exact computations
    short; the identities do not need it).
    """

    def __init__(self, n_states: int = 3, n_actions: int = 2, horizon: int = 4, seed: int = 0):
        rng = np.random.default_rng(seed)
        self.n_states, self.n_actions, self.horizon = n_states, n_actions, horizon
        self.P = torch.as_tensor(rng.dirichlet(np.ones(n_states), size=(n_states, n_actions)))  # [S, A, S]
        self.R = torch.as_tensor(rng.normal(size=(n_states, n_actions)))                       # [S, A]
        self.rho0 = torch.as_tensor(rng.dirichlet(np.ones(n_states)))                           # [S]
        self._rng = np.random.default_rng(seed + 1)

    def random_policy_parameters(self, seed: int = 0) -> torch.Tensor:
        """Logits theta ``[S, A]`` of a tabular softmax policy pi(a|s) = softmax(theta[s])[a]."""
        generator = torch.Generator().manual_seed(seed)
        return torch.randn(self.n_states, self.n_actions, generator=generator, dtype=torch.float64).requires_grad_()

    @staticmethod
    def policy(theta: torch.Tensor) -> torch.Tensor:
        """pi[s, a], shape ``[S, A]`` (differentiable in theta)."""
        return torch.softmax(theta, dim=1)

    def expected_return(self, theta: torch.Tensor) -> torch.Tensor:
        """J(theta) exactly: push the state distribution forward through the T steps (differentiable)."""
        pi = self.policy(theta)
        state_dist, total = self.rho0, torch.zeros((), dtype=torch.float64)
        for _ in range(self.horizon):
            joint = state_dist[:, None] * pi                       # P(s_t = s, a_t = a)  [S, A]
            total = total + (joint * self.R).sum()
            state_dist = torch.einsum("sa,sap->p", joint, self.P)  # P(s_{t+1})  [S]
        return total

    def q_values(self, theta: torch.Tensor) -> torch.Tensor:
        """Q_t(s, a) for t = 0 .. T-1, shape ``[T, S, A]``: the expected reward-to-go from step t after taking a
        in s, then following pi. In a finite horizon it depends on t (fewer steps remain later)."""
        pi = self.policy(theta).detach()
        q = torch.zeros(self.horizon, self.n_states, self.n_actions, dtype=torch.float64)
        v_next = torch.zeros(self.n_states, dtype=torch.float64)         # V_T = 0: nothing after the end
        for t in reversed(range(self.horizon)):
            q[t] = self.R + torch.einsum("sap,p->sa", self.P, v_next)    # Bellman equation for Q_t
            v_next = (pi * q[t]).sum(dim=1)                              # V_t(s) = E_a[Q_t(s, a)]
        return q

    def sample(self, theta: torch.Tensor, n: int):
        """n trajectories of the policy, all at once: ``states``, ``actions`` (int64) and ``rewards``
        (float64), each of shape ``[n, T]``."""
        pi = self.policy(theta).detach().numpy()
        P, R = self.P.numpy(), self.R.numpy()

        def draw(probs):  # one sample per row of probs [n, k], by inverting the cumulative distribution
            u = self._rng.random((len(probs), 1))
            return np.minimum((probs.cumsum(axis=1) < u).sum(axis=1), probs.shape[1] - 1)

        states = np.zeros((n, self.horizon), dtype=np.int64)
        actions = np.zeros_like(states)
        s = draw(np.broadcast_to(self.rho0.numpy(), (n, self.n_states)))
        for t in range(self.horizon):
            a = draw(pi[s])
            states[:, t], actions[:, t] = s, a
            s = draw(P[s, a])
        return torch.as_tensor(states), torch.as_tensor(actions), torch.as_tensor(R[states, actions])

    def log_prob(self, theta: torch.Tensor, states: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """log pi(a_t|s_t) for every sampled step, shape ``[n, T]`` (differentiable in theta)."""
        return torch.log_softmax(theta, dim=1)[states, actions]
