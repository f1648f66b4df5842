"""Exercise 3.1: the Double DQN target, from a batch of Q-values.

Write :func:`double_dqn_target` below, then check your work with the grader::

    python -m spinup_lite.grade exercises/problem_set_3/exercise3_1.py

or run this file (``python exercises/problem_set_3/exercise3_1.py``), which does the same.

Plain DQN builds its target with the target network alone: ``r + gamma * (1 - d) * max_a Q_targ(s', a)``.
The same network both picks the action and says how good it is, so an action whose value it happens to
overestimate is the one it picks, and the target is biased upward. Double DQN separates the two jobs: the
online network picks the action, ``a* = argmax_a Q(s', a)``, and the target network says how good that action
is, ``Q_targ(s', a*)``. The formula and the reasons are on the DQN page of the book.
"""
import torch

EXERCISE = "3.1"


def double_dqn_target(rew, done, q_next_online, q_next_target, gamma):
    """Double DQN's Bellman target for every transition of the batch.

    Args:
        rew (torch.Tensor): rewards ``r``, shape ``[B]``.
        done (torch.Tensor): ``d``, shape ``[B]``: 1.0 where the next state ``s'`` is terminal (the episode
            ended there; a time limit is not terminal), else 0.0.
        q_next_online (torch.Tensor): ``Q(s', a)`` of the online network for every action, shape ``[B, A]``.
        q_next_target (torch.Tensor): ``Q_targ(s', a)`` of the target network for every action, ``[B, A]``.
        gamma (float): the discount factor.

    Returns:
        torch.Tensor of shape ``[B]``: ``r + gamma * (1 - d) * Q_targ(s', argmax_a Q(s', a))``, carrying no
        gradient (the Q-values may come straight out of the networks), and leaving the inputs unchanged.
    """
    #######################
    #                     #
    #   YOUR CODE HERE    #
    #                     #
    #######################
    raise NotImplementedError("double_dqn_target is not implemented yet: fill in the body of "
                              "double_dqn_target in exercise3_1.py")


if __name__ == "__main__":
    from spinup_lite.grade.__main__ import main
    raise SystemExit(main([__file__]))
