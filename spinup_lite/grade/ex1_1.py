"""Exercise 1.1, Gaussian log-likelihood: inputs, reference and evaluation (run in the grader process).

The reference is the closed form in float64 with numpy (the log-density and its gradients with respect to
``mu`` and ``log_std``; ``tests/grade/test_exercise1_1.py`` checks it against ``torch.distributions.Normal``
and autograd), so grading exercise 1.1 never imports torch in the grader's process: only the sandboxed process
running the submission does. The known mistakes below are the ones students make most often; when a wrong
answer matches one exactly, the report says which.

A small stabilising epsilon added to the standard deviation is a legitimate answer: the original Spinning Up
solution divides by ``exp(log_std) + 1e-8``. Replacing ``std`` by ``std + eps`` changes each dimension's term
``-0.5 z**2 - log(std)`` (``z = (x - mu) / std``) by about ``(z**2 - 1) * eps / std`` (first order), which is
negligible for ordinary standard deviations but not for the hidden check's smallest ones (``exp(-8)``, about
3.4e-4, where it reaches a few 1e-3). So every comparison also allows ``sum_d (z_d**2 + 1) * STD_EPS / std_d``
(:func:`epsilon_slack`): any epsilon up to ``STD_EPS`` added to the standard deviation passes, in the squared
term, in the log term or in both. A larger one fails that check, and the report names it.
"""
import math

import numpy as np

from spinup_lite.grade import compare

ATOL, RTOL = 1e-4, 1e-5
STD_EPS = 1e-7            # ten times the epsilon of the original Spinning Up solution (1e-8)
TOO_LARGE_EPS = (1e-6, 1e-5, 1e-4, 1e-3)   # epsilons the report names when an answer matches one of them


def make_case(rng, batch, dim, log_std_low=-1.0, log_std_high=0.5, log_std_shape=None, gradients=False,
              spread=1.0):
    """Random means, log-stds and samples drawn from those Gaussians (float32).

    Args:
        rng (np.random.Generator): where the numbers come from.
        batch, dim (int): the batch size and the dimension of the Gaussians.
        log_std_low, log_std_high (float): log-stds are uniform in this range.
        log_std_shape (tuple or None): shape of ``log_std``; default ``(batch, dim)``, ``(dim,)`` tests
            broadcasting a state-independent log-std over the batch.
        gradients (bool): also ask the probe for the gradients with respect to ``mu`` and ``log_std``.
        spread (float): samples are ``mu + spread * std * z`` with ``z`` standard normal.
    """
    log_std_shape = (batch, dim) if log_std_shape is None else tuple(log_std_shape)
    mu = rng.normal(0.0, 1.0, (batch, dim))
    log_std = rng.uniform(log_std_low, log_std_high, log_std_shape)
    x = mu + spread * np.exp(log_std) * rng.normal(0.0, 1.0, (batch, dim))
    return dict(x=x.astype(np.float32), mu=mu.astype(np.float32), log_std=log_std.astype(np.float32),
                gradients=gradients)


def _float64(case):
    """``x, mu, log_std`` in float64, ``log_std`` broadcast to the shape of ``x``."""
    x, mu = case["x"].astype(np.float64), case["mu"].astype(np.float64)
    return x, mu, np.broadcast_to(case["log_std"].astype(np.float64), x.shape)


def reference(case):
    """Log-likelihoods ``[batch]`` and the gradients of their sum with respect to ``mu`` (``[batch, dim]``) and
    ``log_std`` (its own shape), in float64.

    Per dimension, with ``z = (x - mu) / std``: ``log p = -z**2 / 2 - log_std - log(2 pi) / 2``, so
    ``d log p / d mu = z / std`` and ``d log p / d log_std = z**2 - 1``. A ``log_std`` of shape ``[dim]`` is
    shared by the whole batch, so its gradient is summed over the batch.
    """
    x, mu, log_std = _float64(case)
    std = np.exp(log_std)
    z = (x - mu) / std
    logp = (-0.5 * z ** 2 - log_std - 0.5 * math.log(2 * math.pi)).sum(-1)
    grad_log_std = z ** 2 - 1.0
    shared_axes = tuple(range(grad_log_std.ndim - np.ndim(case["log_std"])))
    return logp, z / std, grad_log_std.sum(axis=shared_axes)


def epsilon_slack(case):
    """``[batch]``: how much adding at most ``STD_EPS`` to the standard deviations can change each
    log-likelihood, ``sum_d (z_d**2 + 1) * STD_EPS / std_d`` (a first-order bound; see the module's docstring)."""
    x, mu, log_std = _float64(case)
    std = np.exp(log_std)
    return ((((x - mu) / std) ** 2 + 1.0) * STD_EPS / std).sum(-1)


def known_mistakes(case):
    """(description, wrong log-likelihoods) pairs for the usual slips."""
    x, mu, log_std = _float64(case)
    z2 = ((x - mu) / np.exp(log_std)) ** 2
    const = 0.5 * math.log(2 * math.pi)
    too_large = [("add an epsilon of %g to the standard deviation: with standard deviations as small as %.2g that "
                  "changes the result, so use a smaller one (up to %g is allowed) or none"
                  % (eps, float(np.exp(log_std).min()), STD_EPS),
                  (-0.5 * ((x - mu) / (np.exp(log_std) + eps)) ** 2 - log_std - const).sum(-1))
                 for eps in TOO_LARGE_EPS]
    return [
        ("leave out the log-std term (-log_std summed over the dimensions)", (-0.5 * z2 - const).sum(-1)),
        ("leave out the constant -0.5*log(2*pi) for each dimension", (-0.5 * z2 - log_std).sum(-1)),
        ("forget the factor 1/2 in front of the squared term", (-z2 - log_std - const).sum(-1)),
        ("add the log-std term instead of subtracting it", (-0.5 * z2 + log_std - const).sum(-1)),
        ("divide (x - mu)^2 by the standard deviation instead of the variance",
         (-0.5 * (x - mu) ** 2 / np.exp(log_std) - log_std - const).sum(-1)),
        ("take the mean over the dimensions instead of the sum", (-0.5 * z2 - log_std - const).mean(-1)),
    ] + too_large


def shape_hint_for(batch, dim):
    def hint(got):
        if got == (batch, dim):
            return ("You returned one value per action dimension; a diagonal Gaussian's log-likelihood is the "
                    "sum over the last axis (dim=-1), one number per batch element.")
        if got == (dim,) and dim != batch:
            return "You summed over the batch axis (dim=0); sum over the last axis (the dimensions) instead."
        if got == ():
            return "You returned a single number; sum over the last axis only, giving one value per batch element."
        if got == (batch, 1):
            return "Sum with keepdim=False (the default): the result should have shape [batch], not [batch, 1]."
        return None
    return hint


def evaluate_values(case, meta, arrays):
    expected, _, _ = reference(case)
    batch, dim = case["x"].shape
    return compare.check_values(meta.get("result"), arrays.get("result"), expected, "log-likelihoods",
                                atol=ATOL, rtol=RTOL, shape_hint=shape_hint_for(batch, dim),
                                mistakes=known_mistakes(case), slack=epsilon_slack(case),
                                slack_text="what adding up to %g to the standard deviations changes" % STD_EPS)


def evaluate_gradients(case, meta, arrays):
    passed, message = evaluate_values(case, meta, arrays)
    if not passed:
        return False, message
    _, grad_mu, grad_log_std = reference(case)
    hint = "did you convert to numpy or call .detach()/.item() inside the function?"
    return compare.combine(
        (passed, message),
        compare.check_gradient(arrays.get("grad_mu"), grad_mu, "mu", missing_hint=hint),
        compare.check_gradient(arrays.get("grad_log_std"), grad_log_std, "log_std", missing_hint=hint))
