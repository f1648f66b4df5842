"""Which observation and action spaces each algorithm can work with, checked before anything is built.

These checks need nothing but Gymnasium's spaces, so they live here, below the algorithms: the training
functions call them when they make their environments, and the launcher (:mod:`spinup_lite.utils.checks`)
calls :func:`check_spaces` before it creates a run folder. ``spinup_lite.utils`` imports nothing from
``spinup_lite.algos`` (a test scans the files for it).
"""
import numpy as np
from gymnasium import spaces

from spinup_lite.utils.errors import UserError

CONTINUOUS_OFF_POLICY = ("ddpg", "td3", "sac")     # actors squash to symmetric Box bounds
DISCRETE_OFF_POLICY = ("dqn",)                    # one Q-value per discrete action


def check_action_space(action_space, algo_name):
    """Raise :class:`UserError` unless ``action_space`` is a bounded, symmetric ``Box`` (low == -high).

    The actors of DDPG, TD3 and SAC squash their output with tanh and multiply by ``high``, which covers
    ``[low, high]`` only when the bounds are finite and symmetric.
    """
    if not isinstance(action_space, spaces.Box):
        raise UserError("%s needs a continuous (Box) action space but the environment's is %s; use dqn, vpg, "
                        "trpo or ppo for discrete actions" % (algo_name, type(action_space).__name__))
    if not (np.all(np.isfinite(action_space.high)) and np.allclose(action_space.low, -action_space.high)):
        raise UserError("%s needs finite action bounds with low == -high, got low=%s high=%s; wrap the "
                        "environment in gymnasium.wrappers.RescaleAction(env, -1, 1)"
                        % (algo_name, action_space.low, action_space.high))


def check_discrete_actions(action_space, algo_name):
    """Raise :class:`UserError` unless ``action_space`` is a ``Discrete`` space numbered from 0 (DQN's
    network outputs one Q-value per action index)."""
    if not isinstance(action_space, spaces.Discrete):
        raise UserError("%s needs a discrete (Discrete) action space but the environment's is %s; use ddpg, "
                        "td3, sac, vpg, trpo or ppo for continuous actions"
                        % (algo_name, type(action_space).__name__))
    if action_space.start != 0:
        raise UserError("%s numbers discrete actions from 0, but the environment has %s; shift the actions "
                        "with a gymnasium.ActionWrapper" % (algo_name, action_space))


def check_flat_observations(observation_space, algo_name):
    """Raise :class:`UserError` unless the observations are flat vectors (a 1-D ``Box``)."""
    if not isinstance(observation_space, spaces.Box) or len(observation_space.shape) != 1:
        raise UserError("%s needs observations that are flat vectors (a 1-D Box space), got %s; flatten them "
                        "with gymnasium.wrappers.FlattenObservation" % (algo_name, observation_space))


def check_default_actor_critic(observation_space, action_space):
    """Raise :class:`UserError` unless the spaces are ones the default actor-critic can handle.

    Observations must be a flat ``Box`` (a vector); actions a ``Box`` (continuous) or a ``Discrete``.
    """
    if not isinstance(observation_space, spaces.Box) or len(observation_space.shape) != 1:
        raise UserError(
            "the default actor-critic needs a flat Box observation space (a vector), but the environment "
            "has %s; wrap the environment (e.g. gymnasium.wrappers.FlattenObservation) or pass your own "
            "actor_critic" % (observation_space,))
    if isinstance(action_space, spaces.Box):
        if len(action_space.shape) != 1:
            raise UserError("the default actor-critic needs a flat Box action space, but the environment has "
                            "%s; flatten the actions with a wrapper or pass your own actor_critic"
                            % (action_space,))
    elif not isinstance(action_space, spaces.Discrete):
        raise UserError("the default actor-critic supports Box or Discrete action spaces, but the environment "
                        "has %s; choose another environment or pass your own actor_critic" % (action_space,))
    elif action_space.start != 0:
        raise UserError("the default actor-critic numbers discrete actions from 0, but the environment has "
                        "%s; shift the actions with a gymnasium.ActionWrapper or pass your own actor_critic"
                        % (action_space,))


def check_spaces(algo, observation_space, action_space, default_actor_critic=True):
    """Raise UserError unless the algorithm ``algo`` (e.g. ``'sac'``) can work with these spaces.

    DDPG, TD3 and SAC need a symmetric bounded Box of actions, DQN a Discrete one; all need flat Box
    observations, and Box or Discrete actions for the default actor-critics (``default_actor_critic=False``
    skips what only the default actor-critic of an on-policy algorithm needs).
    """
    if algo in CONTINUOUS_OFF_POLICY:
        check_action_space(action_space, algo)
        check_default_actor_critic(observation_space, action_space)
    elif algo in DISCRETE_OFF_POLICY:
        check_discrete_actions(action_space, algo)
        check_flat_observations(observation_space, algo)
    elif default_actor_critic:
        check_default_actor_critic(observation_space, action_space)
