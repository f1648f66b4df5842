"""Networks for the on-policy algorithms (VPG, and also TRPO and PPO, which import them from here).

An actor-critic is one ``nn.Module`` holding two networks that share nothing:

* the **actor** ``pi``: a stochastic policy. Given observations it builds a torch distribution over
  actions, and it can tell the log-probability of given actions under that distribution;
* the **critic** ``v``: an estimate of the on-policy value function V(s), used for advantage estimates.

Two kinds of actor cover the Gymnasium spaces these algorithms support:

* :class:`MLPCategoricalActor` for ``Discrete(n)`` actions: the MLP outputs ``n`` logits;
* :class:`MLPGaussianActor` for ``Box`` actions: the MLP outputs the mean of a diagonal Gaussian; the log
  standard deviations are a separate parameter vector that does not depend on the state.

Shapes used below: ``B`` is the batch size, ``obs_dim`` the length of a (flat) observation, ``act_dim`` the
length of a continuous action. A discrete action is a single integer, so its batch has shape ``[B]``.
"""
import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F
from torch.distributions import Categorical, Independent, Normal
from gymnasium import spaces

from spinup_lite.utils.errors import UserError
# The space check lives below the algorithms (the launcher needs it too); ppo/trpo import it from here.
from spinup_lite.utils.space_checks import check_default_actor_critic as check_spaces


def affine(layer, x):
    """``layer(x)`` for an ``nn.Linear``: ``x W^T + b``, one kernel for one vector as for a batch.

    Why not just ``F.linear``: for a single observation ``[n_in]`` (the rollout's case, once per environment
    step) it runs a matrix-vector product and then a separate addition, while ``torch.addmv`` does
    ``b + W x`` in one call. With the per-call cost of a PyTorch operation (a few microseconds) larger than
    the arithmetic of a 64x64 layer, that is measurable (``bench/bench_rollout.py``).
    """
    if x.dim() == 1:
        return torch.addmv(layer.bias, layer.weight, x)
    return F.linear(x, layer.weight, layer.bias)


class MLP(nn.Module):
    """A fully connected network ``sizes[0] -> sizes[1] -> ... -> sizes[-1]``.

    Args:
        sizes (sequence of int): layer widths, input first, output last.
        activation (type): ``nn.Module`` class used after every hidden layer (e.g. ``nn.Tanh``); the
            output layer is linear.

    Maps ``[..., sizes[0]]`` to ``[..., sizes[-1]]``.
    """

    def __init__(self, sizes, activation):
        super().__init__()
        self.layers = nn.ModuleList(nn.Linear(n_in, n_out) for n_in, n_out in zip(sizes[:-1], sizes[1:]))
        self.activation = activation()

    def forward(self, x):
        # This computes exactly what nn.Sequential(Linear, activation, ..., Linear) would, but skips the
        # module-call machinery (hooks, attribute look-ups), which for one small observation costs more
        # than the arithmetic, and the rollout loop runs this once per environment step.
        *hidden, last = self.layers
        activation = self.activation.forward
        for layer in hidden:
            x = activation(affine(layer, x))
        return affine(last, x)


def numpy_forward(mlp):
    """``mlp``'s forward pass for one input, computed with numpy: a function ``x -> output``.

    What the numpy samplers of the two actors share (see :meth:`MLPGaussianActor.numpy_sampler` for why).
    The weights are numpy views of the parameters' memory, read when the function runs, so an in-place update
    of the parameters is seen at once.

    Returns:
        float32 array ``[sizes[0]]`` -> float32 array ``[sizes[-1]]``; or None when ``mlp`` is not a plain
        :class:`MLP` or its activation is not one of ``NUMPY_ACTIVATIONS``.
    """
    activation = NUMPY_ACTIVATIONS.get(type(mlp.activation))
    if activation is None or type(mlp) is not MLP:
        return None
    *hidden, last = [(layer.weight.detach().numpy(), layer.bias.detach().numpy()) for layer in mlp.layers]

    def forward(x):
        for weight, bias in hidden:
            x = activation(weight @ x + bias)
        return last[0] @ x + last[1]

    return forward


class Actor(nn.Module):
    """Base class of the policies: subclasses say how to build the action distribution.

    The distribution treats one whole action as one outcome, so ``log_prob``, ``entropy`` and
    ``torch.distributions.kl_divergence`` all give one number per state, shape ``[B]``.
    """

    def _distribution(self, obs):
        """The policy's distribution over actions for ``obs`` ``[B, obs_dim]`` (or ``[obs_dim]``)."""
        raise NotImplementedError

    def sample(self, obs):
        """Draw actions for ``obs``; the same as ``self._distribution(obs).sample()``.

        Subclasses may override it with a cheaper formula, since the rollout calls it on every step.
        """
        return self._distribution(obs).sample()

    def mode(self, obs):
        """The most likely action(s) for ``obs``."""
        raise NotImplementedError

    def forward(self, obs, act=None):
        """Return ``(pi, logp_a)``: the distribution for ``obs``, and the log-probability of ``act``.

        Args:
            obs (torch.Tensor): observations, ``[B, obs_dim]``.
            act (torch.Tensor or None): actions taken in those states, ``[B, act_dim]`` (Gaussian) or
                ``[B]`` (categorical). With None, ``logp_a`` is None.

        Returns:
            (torch.distributions.Distribution, torch.Tensor ``[B]`` or None)
        """
        pi = self._distribution(obs)
        logp_a = None
        if act is not None:
            logp_a = pi.log_prob(act)
        return pi, logp_a


class MLPCategoricalActor(Actor):
    """A policy over ``n`` discrete actions: an MLP gives the logits of a categorical distribution."""

    def __init__(self, obs_dim, n_actions, hidden_sizes, activation):
        super().__init__()
        self.logits_net = MLP([obs_dim] + list(hidden_sizes) + [n_actions], activation)

    def _distribution(self, obs):
        # validate_args=False skips argument checks that would cost more than the network on every step
        # (and lets log_prob take the float-valued action indices stored in the buffer).
        return Categorical(logits=self.logits_net(obs), validate_args=False)

    def sample(self, obs):
        # What Categorical.sample does, without building the distribution object.
        probs = torch.softmax(self.logits_net(obs), dim=-1)
        return torch.multinomial(probs.reshape(-1, probs.shape[-1]), 1).reshape(probs.shape[:-1])

    def numpy_sampler(self):
        """``sample`` for one observation, computed with numpy: a function ``obs -> action``.

        The same draw: for one sample, ``torch.multinomial`` picks ``argmax(probs / q)`` with ``q`` drawn
        from an exponential distribution, ``Exp(1)``, one number per action, by PyTorch's generator (a way of
        sampling from a categorical distribution). This does the same, drawing ``q`` with
        ``torch.empty(n).exponential_(1)``, so a seeded run samples the same actions and leaves the generator
        in the same state. Only the softmax is numpy's, which may round the last bit differently: two actions
        whose ``probs / q`` agree to the last bit could then swap, which a seeded test has not met.
        As for the Gaussian sampler, it stays right only while the parameters do not change.

        Returns:
            ``sample(obs)``: float32 array ``[obs_dim]`` -> the action, a numpy integer; or None when
            :func:`numpy_forward` declines ``logits_net``, or a subclass changed ``sample``.
        """
        logits_of = numpy_forward(self.logits_net)
        if logits_of is None or type(self).sample is not MLPCategoricalActor.sample:
            return None
        last = self.logits_net.layers[-1]
        n_actions, dtype = last.out_features, last.weight.dtype    # the shape and dtype of sample()'s probs

        def sample(obs):
            logits = logits_of(obs)
            probs = np.exp(logits - logits.max())
            probs /= probs.sum()
            return np.argmax(probs / torch.empty(n_actions, dtype=dtype).exponential_(1).numpy())

        return sample

    def mode(self, obs):
        """The most likely action (argmax of the logits), ``[B]`` or a scalar tensor."""
        return self.logits_net(obs).argmax(dim=-1)


class MLPGaussianActor(Actor):
    """A diagonal Gaussian policy: an MLP gives the mean, ``log_std`` is a free parameter vector.

    The standard deviation does not depend on the state. It starts at ``exp(-0.5) ~ 0.61`` for every
    action dimension and is learned by the policy gradient like any other parameter.
    """

    def __init__(self, obs_dim, act_dim, hidden_sizes, activation):
        super().__init__()
        self.log_std = nn.Parameter(torch.full((act_dim,), -0.5))
        self.mu_net = MLP([obs_dim] + list(hidden_sizes) + [act_dim], activation)

    def _distribution(self, obs):
        per_dimension = Normal(self.mu_net(obs), torch.exp(self.log_std), validate_args=False)
        # Independent(..., 1) makes the act_dim independent Normals one distribution over whole action
        # vectors: its log_prob and entropy are sums over the last axis, e.g. log_prob -> [B].
        return Independent(per_dimension, 1, validate_args=False)

    def sample(self, obs):
        # mean + std * standard normal noise: a draw from the same Gaussian, without the distribution object;
        # addcmul does the multiply-add in one operation.
        mu = self.mu_net(obs)
        return torch.addcmul(mu, torch.exp(self.log_std), torch.randn_like(mu))

    def mode(self, obs):
        """The mean action, ``[B, act_dim]`` or ``[act_dim]``."""
        return self.mu_net(obs)

    def numpy_sampler(self):
        """``sample`` for one observation, computed with numpy: a function ``obs -> action``.

        Why: the rollout of one environment draws one action per step, and for networks this small the
        PyTorch call of each of ``sample``'s ten operations costs more than its arithmetic; numpy's calls
        are cheaper, so the whole draw takes about a third of the time (``bench/bench_rollout.py``).

        The same draw: the noise is still ``torch.randn``'s, from PyTorch's generator, so a seeded run
        samples the same numbers; only the mean may differ in its last bits, because numpy's
        matrix-vector product adds up in another order. The weights are numpy views of the parameters'
        memory, read when the sampler runs (:func:`numpy_forward`); the standard deviation is taken once, when
        it is made. So the sampler stays right only while the parameters do not change: the rollout makes a
        new one every epoch.

        Returns:
            ``sample(obs)``: float32 array ``[obs_dim]`` -> float32 array ``[act_dim]``, not clipped; or
            None when :func:`numpy_forward` declines ``mu_net`` (another activation or network), or a subclass
            changed ``sample``.
        """
        mu_of = numpy_forward(self.mu_net)
        if mu_of is None or type(self).sample is not MLPGaussianActor.sample:
            return None    # a subclass that samples or maps observations its own way: its sample() is the truth
        with torch.no_grad():
            std = torch.exp(self.log_std).numpy()
        act_dim, dtype = std.shape[0], self.log_std.dtype    # randn_like(mu) in sample() draws this

        def sample(obs):
            return mu_of(obs) + std * torch.randn(act_dim, dtype=dtype).numpy()

        return sample


# The activations numpy_sampler can compute, by their nn.Module class.
NUMPY_ACTIVATIONS = {nn.Tanh: np.tanh, nn.ReLU: lambda x: np.maximum(x, 0)}


class MLPCritic(nn.Module):
    """The value function V(s): an MLP with one output, squeezed so that a batch gives shape ``[B]``."""

    def __init__(self, obs_dim, hidden_sizes, activation):
        super().__init__()
        self.v_net = MLP([obs_dim] + list(hidden_sizes) + [1], activation)

    def forward(self, obs):
        """``obs`` ``[B, obs_dim]`` -> values ``[B]`` (``[obs_dim]`` -> a scalar tensor)."""
        return self.v_net(obs).squeeze(-1)


class MLPActorCritic(nn.Module):
    """The default actor-critic of VPG, TRPO and PPO: separate MLPs for the policy and the value function.

    Args:
        observation_space (gymnasium.spaces.Box): a flat Box; its length is ``obs_dim``.
        action_space (gymnasium.spaces.Box or Discrete): Box gives a Gaussian policy, Discrete a
            categorical one.
        hidden_sizes (sequence of int): widths of the hidden layers, the same for both networks.
        activation (type): ``nn.Module`` class used after every hidden layer.

    Raises:
        UserError: for any other kind of space.
    """

    def __init__(self, observation_space, action_space, hidden_sizes=(64, 64), activation=nn.Tanh):
        super().__init__()
        check_spaces(observation_space, action_space)
        obs_dim = observation_space.shape[0]
        if isinstance(action_space, spaces.Box):
            self.pi = MLPGaussianActor(obs_dim, action_space.shape[0], hidden_sizes, activation)
        else:
            self.pi = MLPCategoricalActor(obs_dim, int(action_space.n), hidden_sizes, activation)
        self.v = MLPCritic(obs_dim, hidden_sizes, activation)

    def step(self, obs):
        """Sample an action and report what the buffer needs, without building a graph.

        Args:
            obs (torch.Tensor): float32 observation ``[obs_dim]`` (or a batch ``[B, obs_dim]``).

        Returns:
            ``(a, v, logp_a)`` as numpy arrays: the sampled action (``[act_dim]`` float32, or an integer
            for a discrete action), the value estimate V(obs) (a scalar), and the log-probability of the
            sampled action (a scalar). With a batch, each gains a leading ``B`` axis.
        """
        with torch.no_grad():
            pi = self.pi._distribution(obs)
            a = pi.sample()
            logp_a = pi.log_prob(a)
            v = self.v(obs)
        return a.numpy(), v.numpy(), logp_a.numpy()

    def rollout_sampler(self):
        """What the rollout of a single environment may call instead of ``act``: ``obs -> action`` in numpy.

        The policy's ``numpy_sampler`` (:meth:`MLPGaussianActor.numpy_sampler`,
        :meth:`MLPCategoricalActor.numpy_sampler`): the same draw as ``act(obs)``, for a fraction of the cost
        for one observation. None (the rollout then calls ``act``) for the cases numpy_sampler declines, for
        another kind of policy, and for a subclass that overrides ``act``, whose own way of acting must be
        the one used.
        """
        if type(self).act is not MLPActorCritic.act or not isinstance(self.pi, (MLPGaussianActor,
                                                                              MLPCategoricalActor)):
            return None
        return self.pi.numpy_sampler()

    def act(self, obs, deterministic=False):
        """The action(s) to send to the environment for ``obs`` ``[obs_dim]`` or ``[B, obs_dim]``.

        Args:
            obs (torch.Tensor): float32 observation(s).
            deterministic (bool): return the most likely action (argmax for discrete actions, the mean for
                a Gaussian) instead of a sample.

        Returns:
            numpy array: ``[act_dim]`` (or ``[B, act_dim]``) for Box actions, an integer (or ``[B]``) for
            Discrete ones. Not clipped to the action bounds; the caller clips when stepping the env.
        """
        # inference_mode: like no_grad, and a little cheaper still (the result never meets autograd).
        with torch.inference_mode():
            if deterministic:
                return self.pi.mode(obs).numpy()
            return self.pi.sample(obs).numpy()
