"""The public checks: what the grader tests, with inputs you can reproduce yourself.

Each check's inputs come from a fixed seed, so running the grader twice gives the same public numbers. The
grader also runs hidden checks (``hidden_checks.py``) with fresh random inputs every time and with edge cases,
so an answer that only fits these public inputs still fails. See each exercise's page in the book for what
is expected.
"""
from spinup_lite.grade.base import Check, Later

# Imported when a check first needs them (they import torch): see base.later.
ex1_1, ex1_2, ex1_3 = Later("ex1_1"), Later("ex1_2"), Later("ex1_3")
ex3_1 = Later("ex3_1")


def fixed(seed, builder, **kwargs):
    """A case builder that ignores the run's random generator and always uses ``seed``."""
    def build(rng):
        import numpy as np    # here, not at the top: naming the checks imports nothing heavy (see base.later)
        return builder(np.random.default_rng(seed), **kwargs)
    return build


PUBLIC = {
    "1.1": [
        Check("random batch (batch 32, dim 4)", 3, "gaussian_likelihood",
              fixed(101, ex1_1.make_case, batch=32, dim=4), ex1_1.evaluate_values),
        Check("gradients flow back to mu and log_std", 1, "gaussian_likelihood",
              fixed(102, ex1_1.make_case, batch=8, dim=3, gradients=True), ex1_1.evaluate_gradients),
    ],
    "1.2": [
        Check("pi.log_std is a trainable parameter of shape [act_dim]", 1, "ppo_actor_critic",
              fixed(201, ex1_2.make_case, obs_dim=5, act_dim=3, batch=16, part="log_std"), ex1_2.evaluate_log_std),
        Check("pi(obs, act): diagonal Gaussian log-probabilities of shape [batch]", 2, "ppo_actor_critic",
              fixed(202, ex1_2.make_case, obs_dim=5, act_dim=3, batch=16, part="log_prob"),
              ex1_2.evaluate_log_prob),
        Check("the mean depends on the observation, the standard deviation does not", 1, "ppo_actor_critic",
              fixed(203, ex1_2.make_case, obs_dim=5, act_dim=3, batch=16, part="log_prob"),
              ex1_2.evaluate_state_dependence),
        Check("step(obs) and act(obs, deterministic=True)", 1, "ppo_actor_critic",
              fixed(204, ex1_2.make_case, obs_dim=5, act_dim=3, batch=16, part="step"), ex1_2.evaluate_step),
    ],
    "1.3": [
        Check("compute_target: clipped double-Q target with target policy smoothing", 3, "td3",
              fixed(301, ex1_3.make_case, part="target"), ex1_3.evaluate_target),
        Check("compute_target: the target carries no gradient", 1, "td3",
              fixed(302, ex1_3.make_case, part="target"), ex1_3.evaluate_target_no_grad),
        Check("compute_loss_q: value, and gradients reach q1 and q2 only", 2, "td3",
              fixed(303, ex1_3.make_case, part="loss_q"), ex1_3.evaluate_loss_q),
        Check("compute_loss_pi: value, and gradients reach pi", 2, "td3",
              fixed(304, ex1_3.make_case, part="loss_pi"), ex1_3.evaluate_loss_pi),
    ],
    "3.1": [
        Check("double_dqn_target: random batch (batch 32, 4 actions)", 3, "double_dqn_target",
              fixed(311, ex3_1.make_case), ex3_1.evaluate_target),
        Check("double_dqn_target: the target carries no gradient", 1, "double_dqn_target",
              fixed(312, ex3_1.make_case, batch=8), ex3_1.evaluate_target_no_grad),
    ],
}
