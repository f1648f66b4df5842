"""The hidden checks: fresh random inputs on every run, and edge cases.

They are kept out of the exercise files so that the exercise's public numbers cannot simply be hard-coded,
and their inputs are drawn from a new seed each time the grader runs (printed in the report, so that a run
can be reproduced with ``--seed``). They are not secret from someone who reads the installed package; they
are there to make sure an answer works in general, not only on the examples.
"""
from spinup_lite.grade.base import Check, Later

# Imported when a check first needs them (they import torch): see base.later.
ex1_1, ex1_2, ex1_3 = Later("ex1_1"), Later("ex1_2"), Later("ex1_3")
ex3_1 = Later("ex3_1")


def drawn(builder, **kwargs):
    """A case builder that draws its numbers from the run's random generator."""
    return lambda rng: builder(rng, **kwargs)


HIDDEN = {
    "1.1": [
        Check("fresh random batch (batch 100, dim 6)", 2, "gaussian_likelihood",
              drawn(ex1_1.make_case, batch=100, dim=6), ex1_1.evaluate_values, hidden=True),
        Check("single-dimension Gaussians (dim 1)", 1, "gaussian_likelihood",
              drawn(ex1_1.make_case, batch=20, dim=1), ex1_1.evaluate_values, hidden=True),
        Check("batch of one", 1, "gaussian_likelihood",
              drawn(ex1_1.make_case, batch=1, dim=5), ex1_1.evaluate_values, hidden=True),
        Check("log_std of shape [dim], broadcast over the batch", 1, "gaussian_likelihood",
              drawn(ex1_1.make_case, batch=16, dim=3, log_std_shape=(3,), gradients=True),
              ex1_1.evaluate_gradients, hidden=True),
        Check("very small and very large standard deviations", 1, "gaussian_likelihood",
              drawn(ex1_1.make_case, batch=40, dim=4, log_std_low=-8.0, log_std_high=5.0, spread=3.0),
              ex1_1.evaluate_values, hidden=True),
    ],
    "1.2": [
        Check("single-dimension action (act_dim 1, like InvertedPendulum)", 1, "ppo_actor_critic",
              drawn(ex1_2.make_case, obs_dim=4, act_dim=1, batch=12, part="log_prob"), ex1_2.evaluate_log_prob,
              hidden=True),
        Check("batch of one", 1, "ppo_actor_critic",
              drawn(ex1_2.make_case, obs_dim=6, act_dim=2, batch=1, part="log_prob"), ex1_2.evaluate_log_prob,
              hidden=True),
        Check("larger spaces (obs_dim 17, act_dim 6), step() included", 1, "ppo_actor_critic",
              drawn(ex1_2.make_case, obs_dim=17, act_dim=6, batch=30, part="step", hidden_sizes=(64, 64)),
              ex1_2.evaluate_step, hidden=True),
        Check("training: PPO on InvertedPendulum-v5, 20 epochs x 4000 steps", 5, "ppo_training",
              ex1_2.make_training_case, ex1_2.evaluate_training, hidden=True, time_limit=3600.0, training=True),
    ],
    "1.3": [
        Check("compute_target: fresh random batch, other gamma and noise settings", 1, "td3",
              drawn(ex1_3.make_case, part="target", batch=64, gamma=0.9, target_noise=0.3, noise_clip=0.4),
              ex1_3.evaluate_target, hidden=True),
        Check("compute_target: large noise is clipped to [-noise_clip, noise_clip]", 2, "td3",
              drawn(ex1_3.make_case, part="target", epsilon_scale=6.0, act_limit=10.0), ex1_3.evaluate_target,
              hidden=True),
        Check("compute_target: the target action is clipped to the action limits", 1, "td3",
              drawn(ex1_3.make_case, part="target", act_limit=0.2, noise_clip=0.5, target_noise=0.5),
              ex1_3.evaluate_target, hidden=True),
        Check("compute_target: terminal transitions (done = 1) do not bootstrap", 1, "td3",
              drawn(ex1_3.make_case, part="target", done_fraction=0.7), ex1_3.evaluate_target, hidden=True),
        Check("compute_target: single-dimension action (act_dim 1)", 1, "td3",
              drawn(ex1_3.make_case, part="target", act_dim=1, obs_dim=4), ex1_3.evaluate_target, hidden=True),
        Check("compute_loss_q: batch of one", 1, "td3",
              drawn(ex1_3.make_case, part="loss_q", batch=1), ex1_3.evaluate_loss_q, hidden=True),
        Check("compute_loss_pi: single-dimension action, batch of 5", 1, "td3",
              drawn(ex1_3.make_case, part="loss_pi", batch=5, act_dim=1), ex1_3.evaluate_loss_pi, hidden=True),
    ],
    "3.1": [
        Check("double_dqn_target: fresh random batch, gamma 0.9, 18 actions (as many as Atari's)", 2,
              "double_dqn_target", drawn(ex3_1.make_case, batch=64, n_actions=18, gamma=0.9),
              ex3_1.evaluate_target, hidden=True),
        Check("double_dqn_target: terminal transitions (done = 1) do not bootstrap", 1, "double_dqn_target",
              drawn(ex3_1.make_case, done_fraction=0.8), ex3_1.evaluate_target, hidden=True),
        Check("double_dqn_target: batch of one, two actions", 1, "double_dqn_target",
              drawn(ex3_1.make_case, batch=1, n_actions=2), ex3_1.evaluate_target, hidden=True),
        Check("double_dqn_target: the inputs are not changed in place", 1, "double_dqn_target",
              drawn(ex3_1.make_case, batch=16), ex3_1.evaluate_inputs_unchanged, hidden=True),
    ],
}
