"""The simplest policy gradient, in PyTorch: a categorical policy trained with

    g = 1/|D| * sum over trajectories tau in D of sum_t grad log pi(a_t|s_t) * R(tau)

Run it:

    python -m spinup_lite.examples.pg_math.simple_pg --env CartPole-v1

Each epoch collects at least ``batch_size`` steps of complete episodes with the current policy, then takes
one gradient step on a "loss" whose gradient is the policy-gradient estimate above. ``rtg_pg`` is this
program with other weights (the reward-to-go instead of R(tau)): ``train(..., weights=...)``.
"""

from __future__ import annotations

import argparse
import sys
from typing import Callable, Sequence

import numpy as np
import torch
import torch.nn as nn
from torch.distributions import Categorical

from spinup_lite.utils.errors import UserError

Weights = Callable[[Sequence[float]], np.ndarray]


def mlp(sizes: Sequence[int], activation=nn.Tanh, output_activation=nn.Identity) -> nn.Sequential:
    """A fully connected network with layer sizes ``sizes`` (input first, output last)."""
    layers = []
    for j in range(len(sizes) - 1):
        act = activation if j < len(sizes) - 2 else output_activation
        layers += [nn.Linear(sizes[j], sizes[j + 1]), act()]
    return nn.Sequential(*layers)


def get_policy(logits_net: nn.Module, obs: torch.Tensor) -> Categorical:
    """The action distribution pi(.|s): ``obs`` is ``[obs_dim]`` or ``[batch, obs_dim]``."""
    return Categorical(logits=logits_net(obs))


def sample_action(logits_net: nn.Module, obs: np.ndarray) -> int:
    """One action drawn from pi(.|obs) for ``obs`` of shape ``[obs_dim]``.

    The same distribution as ``get_policy(logits_net, obs).sample()``, drawn without building a
    Categorical object at every environment step (the loss, computed once per batch, still uses one).
    """
    with torch.no_grad():  # acting needs no gradient; the update recomputes log pi on the whole batch
        probs = torch.softmax(logits_net(torch.as_tensor(obs, dtype=torch.float32)), dim=-1)
        return int(torch.multinomial(probs, num_samples=1))


def compute_loss(logits_net: nn.Module, obs: torch.Tensor, act: torch.Tensor,
                 weights: torch.Tensor) -> torch.Tensor:
    """A "loss" whose gradient, on data from the current policy, is minus the policy-gradient estimate.

    Shapes: ``obs`` ``[N, obs_dim]``, ``act`` ``[N]`` (integer actions), ``weights`` ``[N]`` (the weight of
    each log-probability: R(tau) here, the reward-to-go in rtg_pg). The minus sign turns the optimizer's
    descent into gradient ascent on the expected return. Its value says nothing about performance.
    """
    logp = get_policy(logits_net, obs).log_prob(act)
    return -(logp * weights).mean()


def run_episode(env, logits_net: nn.Module):
    """Play one episode from ``env.reset()`` with the current policy.

    Returns ``(observations, actions, rewards)`` with shapes ``[T, obs_dim]`` (float32), ``[T]`` (int) and
    ``[T]`` (float), for an episode of T steps: ``rewards[t]`` follows ``actions[t]`` taken in ``observations[t]``.
    The episode ends when the environment says terminated or truncated (CartPole-v1 truncates at 500 steps).
    """
    obs, _ = env.reset()
    observations, actions, rewards = [], [], []
    while True:
        act = sample_action(logits_net, obs)
        observations.append(obs)
        actions.append(act)
        obs, rew, terminated, truncated, _ = env.step(act)
        rewards.append(float(rew))
        if terminated or truncated:
            return np.array(observations, dtype=np.float32), np.array(actions), np.array(rewards)


def episode_return(rewards: Sequence[float]) -> np.ndarray:
    """The weight of every step of an episode is the episode's whole return R(tau)."""
    return np.full(len(rewards), float(np.sum(rewards)))


def make_env(env_name: str):
    """``gym.make(env_name)`` after checking that this program can train on it (a one-line UserError if not)."""
    import gymnasium as gym

    from spinup_lite.run import check_env_id

    check_env_id(env_name)
    env = gym.make(env_name)
    if not isinstance(env.action_space, gym.spaces.Discrete):
        env.close()
        raise UserError("%s has a %s action space, but this program's categorical policy needs discrete actions; "
                        "try CartPole-v1 or Acrobot-v1, or train continuous control with "
                        "python -m spinup_lite.run vpg --env %s"
                        % (env_name, type(env.action_space).__name__, env_name))
    if not (isinstance(env.observation_space, gym.spaces.Box) and len(env.observation_space.shape) == 1):
        env.close()
        raise UserError("%s has %s observations, but this program's network reads flat vectors (a 1-D Box); "
                        "try CartPole-v1 or Acrobot-v1" % (env_name, env.observation_space))
    return env


def check_positive(name: str, value, kind=int):
    """Raise a UserError unless ``value`` is a positive number of type ``kind``."""
    if isinstance(value, bool) or not isinstance(value, (int, float) if kind is float else int) or not value > 0:
        raise UserError("%s must be a positive %s, got %r" % (name, "number" if kind is float else "integer", value))


def train(env_name: str = "CartPole-v1", hidden_sizes: Sequence[int] = (32,), lr: float = 1e-2,
          epochs: int = 50, batch_size: int = 5000, seed: int = 0, weights: Weights = episode_return,
          verbose: bool = True):
    """Train a categorical MLP policy with the simplest policy gradient.

    Args:
        env_name: a Gymnasium id with discrete actions and flat observations, e.g. ``"CartPole-v1"``.
        hidden_sizes: sizes of the hidden layers of the policy network.
        lr: learning rate of Adam.
        epochs: number of policy updates; each uses a fresh batch.
        batch_size: least number of environment steps per batch (the last episode is always finished).
        seed: seeds torch (network and action sampling) and the environment.
        weights: ``weights(rewards) -> [T]`` array, the weight of each step of an episode with rewards
            ``rewards`` (length T). :func:`episode_return` gives R(tau) at every step.
        verbose: print one line per epoch.

    Returns:
        ``(logits_net, history)``: the trained network (observation ``[obs_dim]`` -> logits ``[n_actions]``)
        and one dict per epoch with ``epoch``, ``loss``, ``mean_return``, ``mean_length``, ``episodes``.
    """
    check_positive("epochs", epochs)
    check_positive("batch_size", batch_size)
    check_positive("lr", lr, float)
    if not hidden_sizes:
        raise UserError("hidden_sizes needs at least one layer size, e.g. 32")
    for size in hidden_sizes:
        check_positive("each hidden layer size", size)
    env = make_env(env_name)
    torch.manual_seed(seed)
    env.reset(seed=seed)  # seeds the environment's random generator once; run_episode resets it again
    obs_dim, n_acts = env.observation_space.shape[0], int(env.action_space.n)
    logits_net = mlp([obs_dim, *hidden_sizes, n_acts])
    optimizer = torch.optim.Adam(logits_net.parameters(), lr=lr)

    def train_one_epoch():
        batch_obs, batch_acts, batch_weights, batch_rets = [], [], [], []  # one entry per episode
        while sum(len(acts) for acts in batch_acts) < batch_size:  # whole episodes: R(tau) needs the end
            obs, acts, rews = run_episode(env, logits_net)
            batch_obs.append(obs)
            batch_acts.append(acts)
            batch_weights.append(weights(rews))  # the one line rtg_pg changes, through `weights`
            batch_rets.append(rews.sum())
        optimizer.zero_grad()
        loss = compute_loss(logits_net, torch.as_tensor(np.concatenate(batch_obs)),
                            torch.as_tensor(np.concatenate(batch_acts)),
                            torch.as_tensor(np.concatenate(batch_weights), dtype=torch.float32))
        loss.backward()
        optimizer.step()
        return loss.item(), batch_rets, [len(acts) for acts in batch_acts]

    history = []
    for epoch in range(1, epochs + 1):
        loss, rets, lens = train_one_epoch()
        history.append(dict(epoch=epoch, loss=loss, mean_return=float(np.mean(rets)),
                            mean_length=float(np.mean(lens)), episodes=len(rets)))
        if verbose:
            print("epoch: %3d   loss: %8.3f   return: %7.2f   ep_len: %7.2f"
                  % (epoch, loss, history[-1]["mean_return"], history[-1]["mean_length"]), flush=True)
    env.close()
    return logits_net, history


class _Parser(argparse.ArgumentParser):
    """argparse that raises a UserError (printed on one line) instead of printing usage and exiting."""

    def error(self, message):
        raise UserError("%s; `python -m %s --help` lists the options" % (message, self.module))


def main(argv=None, weights: Weights = episode_return, prog: str = "simple_pg",
         description: str = "Train a categorical policy with the simplest policy gradient (weights R(tau)).") -> int:
    """The command line of this program (and of rtg_pg, which passes its own weights). Returns the exit code."""
    parser = _Parser(prog=prog, description=description)
    parser.module = "spinup_lite.examples.pg_math." + prog
    parser.add_argument("--env", "--env_name", dest="env", default="CartPole-v1", help="Gymnasium id (discrete actions)")
    parser.add_argument("--hidden", type=int, nargs="+", default=[32], help="hidden layer sizes, e.g. --hidden 64 64")
    parser.add_argument("--lr", type=float, default=1e-2, help="learning rate of Adam")
    parser.add_argument("--epochs", type=int, default=50, help="number of policy updates")
    parser.add_argument("--batch_size", type=int, default=5000, help="least number of steps per update")
    parser.add_argument("--seed", type=int, default=0)
    try:
        args = parser.parse_args(sys.argv[1:] if argv is None else list(argv))
        torch.set_num_threads(1)  # a network this small is fastest on one thread
        train(env_name=args.env, hidden_sizes=args.hidden, lr=args.lr, epochs=args.epochs,
              batch_size=args.batch_size, seed=args.seed, weights=weights)
    except UserError as err:
        print("%s: error: %s" % (prog, " ".join(str(err).split())), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("%s: interrupted" % prog, file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
