"""Networks for PPO: the same actor-critic as VPG's, imported from :mod:`spinup_lite.algos.vpg.core`.

PPO only changes how the policy is *updated*, not what it looks like, so it shares VPG's networks: MLPs
(64, 64) with tanh for the policy (categorical for Discrete actions, diagonal Gaussian with a
state-independent log standard deviation for Box actions) and for the value function.
"""
from spinup_lite.algos.vpg.core import (MLP, Actor, MLPActorCritic, MLPCategoricalActor, MLPCritic,
                                        MLPGaussianActor, check_spaces)

__all__ = ["MLP", "Actor", "MLPActorCritic", "MLPCategoricalActor", "MLPCritic", "MLPGaussianActor",
           "check_spaces"]
