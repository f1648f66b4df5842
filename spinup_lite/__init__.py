"""spinup_lite: small, readable PyTorch implementations of the key deep RL algorithms.

    >>> from spinup_lite import ppo
    >>> import gymnasium as gym
    >>> ppo(lambda: gym.make("CartPole-v1"), epochs=5)      # doctest: +SKIP

The algorithms are imported on first use, so ``import spinup_lite`` stays quick.
"""
import importlib

__version__ = "0.1.0"

ON_POLICY = ("vpg", "trpo", "ppo")
OFF_POLICY = ("ddpg", "td3", "sac", "dqn")
ALGOS = ON_POLICY + OFF_POLICY

__all__ = list(ALGOS)


def __getattr__(name):
    if name in ALGOS:
        module = importlib.import_module("spinup_lite.algos.%s.%s" % (name, name))
        return getattr(module, name)
    raise AttributeError("module 'spinup_lite' has no attribute %r" % name)


def __dir__():
    return sorted(list(globals()) + list(ALGOS))
