"""Exercise 1.3: TD3's Bellman target and losses, inside a working TD3.

Fill in the three functions marked YOUR CODE HERE. Training runs the real ``spinup_lite.td3``
(``spinup_lite/algos/td3/td3.py``: networks, replay buffer, exploration, delayed policy updates, logging) with
your three functions in place of its own. Then::

    python -m spinup_lite.grade exercises/problem_set_1/exercise1_3.py      # check the three functions
    python exercises/problem_set_1/exercise1_3.py                          # check, then train with them
    python exercises/problem_set_1/exercise1_3.py --use_soln               # train spinup_lite.td3 instead

Running the file first grades the three functions against the reference on fixed batches and trains only if
they pass. Training uses small networks (128, 128), episodes of at most 150 steps and 10 epochs of 5000
steps on InvertedPendulum-v5 (``--env`` picks another task, e.g. Pendulum-v1 or HalfCheetah-v5). Compare the
learning curves of your run and of ``--use_soln``: they should look alike.

The data dict used below is a minibatch from the replay buffer: float32 tensors ``obs`` ``[B, obs_dim]``,
``act`` ``[B, act_dim]``, ``rew`` ``[B]``, ``obs2`` ``[B, obs_dim]`` and ``done`` ``[B]`` (1.0 where ``obs2`` is
terminal). The networks ``ac`` and ``ac_targ`` have ``pi(obs) -> [B, act_dim]`` (within the action limits),
``q1(obs, act) -> [B]`` and ``q2(obs, act) -> [B]``.
"""
import torch

EXERCISE = "1.3"


def compute_target(ac_targ, data, gamma, target_noise, noise_clip, act_limit, epsilon):
    """TD3's Bellman target ``y(r, s', d)`` for every transition of the batch.

    Args:
        ac_targ: the target networks (``pi``, ``q1``, ``q2``).
        data (dict): the minibatch (see the top of this file).
        gamma (float): discount factor.
        target_noise (float): standard deviation of the target policy smoothing noise.
        noise_clip (float): the noise is clipped to ``[-noise_clip, noise_clip]``.
        act_limit (float or 0-d tensor): actions are clipped to ``[-act_limit, act_limit]``.
        epsilon (torch.Tensor): standard normal samples ``[B, act_dim]``; the smoothing noise is
            ``target_noise * epsilon`` (before clipping). Use these, do not draw your own.

    Returns:
        torch.Tensor ``[B]``, with no gradient (compute it under ``torch.no_grad()``).
    """
    #######################
    #                     #
    #   YOUR CODE HERE    #
    #                     #
    #######################
    raise NotImplementedError("compute_target is not implemented yet: fill in compute_target in exercise1_3.py")


def compute_loss_q(ac, data, target):
    """The loss of both Q-functions against the target: ``mean((Q1 - y)^2) + mean((Q2 - y)^2)``.

    Args:
        ac: the main networks. data (dict): the minibatch. target (torch.Tensor): ``y`` from
        :func:`compute_target`, shape ``[B]``.

    Returns:
        ``(loss_q, info)``: a scalar tensor and ``dict(Q1Vals=..., Q2Vals=...)`` holding the Q-values as
        numpy arrays ``[B]`` (for the logger).
    """
    #######################
    #   YOUR CODE HERE    #
    #######################
    raise NotImplementedError("compute_loss_q is not implemented yet: fill in compute_loss_q in exercise1_3.py")


def compute_loss_pi(ac, data):
    """The policy loss: minus the mean of ``Q1(s, pi(s))`` over the batch's observations (a scalar tensor)."""
    #######################
    #   YOUR CODE HERE    #
    #######################
    raise NotImplementedError("compute_loss_pi is not implemented yet: fill in compute_loss_pi in exercise1_3.py")


def main(argv=None):
    """Grade the three functions above, then train ``spinup_lite.td3`` with them in place of its own."""
    from spinup_lite.grade.td3_harness import exercise1_3_main
    return exercise1_3_main(__file__, (compute_target, compute_loss_q, compute_loss_pi), argv)


if __name__ == "__main__":
    raise SystemExit(main())
