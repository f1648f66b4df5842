"""Exercise 3.1, the Double DQN target from a batch: inputs, reference and evaluation (run in the grader).

A case is a minibatch as the DQN update sees it after both networks have looked at the next states: rewards
``rew`` ``[B]``, terminal flags ``done`` ``[B]``, and the Q-values of every action at ``s'`` from the online
network (``q_next_online`` ``[B, A]``) and from the target network (``q_next_target`` ``[B, A]``). The two
tables are drawn independently, so on most rows the online network's best action is not the target
network's, and the plain-DQN target differs from the Double DQN one.
"""
import numpy as np
import torch

from spinup_lite.grade import compare

ATOL, RTOL = 1e-5, 1e-5


def make_case(rng, batch=32, n_actions=4, gamma=0.99, done_fraction=0.3):
    """A random batch (float32): rewards, done flags and the two networks' Q-values at the next states."""
    return dict(gamma=gamma,
                rew=rng.normal(0, 1, batch).astype(np.float32),
                done=(rng.uniform(size=batch) < done_fraction).astype(np.float32),
                q_next_online=rng.normal(0, 3, (batch, n_actions)).astype(np.float32),
                q_next_target=rng.normal(0, 3, (batch, n_actions)).astype(np.float32))


def target_variants(case):
    """The reference target and the usual wrong ones, as a dict description -> [B] float64 array."""
    r, d = case["rew"].astype(np.float64), case["done"].astype(np.float64)
    online, target = case["q_next_online"].astype(np.float64), case["q_next_target"].astype(np.float64)
    gamma, rows = case["gamma"], np.arange(len(r))

    def backup(q_next, mask=True):
        return r + gamma * ((1 - d) if mask else 1.0) * q_next

    double = target[rows, online.argmax(-1)]
    return {
        "reference": backup(double),
        "take the target network's own maximum (that is the plain DQN target, not Double DQN)":
            backup(target.max(-1)),
        "take the online network's maximum (choose and evaluate with the same network)": backup(online.max(-1)),
        "swap the roles: choose the action with the target network and evaluate it with the online one":
            backup(online[rows, target.argmax(-1)]),
        "choose the action with argmin instead of argmax": backup(target[rows, online.argmin(-1)]),
        "forget the (1 - done) mask, so terminal states bootstrap": backup(double, mask=False),
        "average the target network's Q-values over the actions instead of picking one":
            backup(target.mean(-1)),
    }


def _shape_hint(batch, n_actions):
    def hint(got):
        if got == (batch, 1):
            return ("Your target has shape [batch, 1]: after gather(), squeeze the last axis (or index with "
                    "[torch.arange(B), a]) so that the target has shape [batch].")
        if got == (batch, n_actions):
            return ("Your target has one value per action; pick one Q-value per row (the target network's "
                    "value of the online network's best action).")
        if got == (batch, batch):
            return ("Your target has shape [batch, batch]: a [batch, 1] tensor was broadcast against a [batch] "
                    "one. Check the shapes of the rewards, the done flags and the picked Q-values.")
        return None
    return hint


def evaluate_target(case, meta, arrays):
    return compare.check_against_variants(
        meta.get("target"), arrays.get("target"), target_variants(case),
        "Double DQN target y = r + gamma (1 - d) Q_targ(s', argmax_a Q(s', a))",
        atol=ATOL, rtol=RTOL, shape_hint=_shape_hint(*case["q_next_online"].shape))


def evaluate_target_no_grad(case, meta, arrays):
    return compare.without_gradient(
        evaluate_target(case, meta, arrays), meta.get("target"),
        "the target carries a gradient (requires_grad=True): compute it under torch.no_grad() or from detached "
        "Q-values, so that the loss never pushes the target itself")


def evaluate_inputs_unchanged(case, meta, arrays):
    passed, message = evaluate_target(case, meta, arrays)
    if not passed:
        return False, message
    for name in ("rew", "done", "q_next_online", "q_next_target"):
        after = arrays.get("after_" + name)
        if after is None or not np.array_equal(after, case[name].astype(np.float64)):
            return False, ("your function changed its input %r in place; compute the target in new tensors "
                           "(the update uses the Q-values again after the target)" % name)
    return True, message + "\nand the inputs are unchanged"

