"""Reference solution of exercise 3.1: the Double DQN target.

The online network chooses the next action (``argmax`` over the last axis), the target network evaluates
it (``gather`` picks, in each row, the column of that action). Everything runs under ``torch.no_grad()``:
the target is a fixed number the Q-function is pulled toward, and no gradient may flow into it.
"""
import torch

EXERCISE = "3.1"


def double_dqn_target(rew, done, q_next_online, q_next_target, gamma):
    """``r + gamma (1 - d) Q_targ(s', argmax_a Q(s', a))``, shape ``[B]``, from ``rew`` and ``done`` ``[B]``
    and the next-state Q-values of the online and the target network, ``[B, A]`` each."""
    with torch.no_grad():
        best_action = q_next_online.argmax(dim=-1, keepdim=True)            # [B, 1], chosen by the online net
        value_of_best = q_next_target.gather(-1, best_action).squeeze(-1)   # [B], judged by the target net
        return rew + gamma * (1 - done) * value_of_best


if __name__ == "__main__":
    from spinup_lite.grade.__main__ import main
    raise SystemExit(main([__file__]))
