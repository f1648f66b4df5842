"""Reference solution of exercise 1.1: log-likelihoods of samples under diagonal Gaussians.

For one dimension, ``log N(x; mu, sigma) = -(x - mu)^2 / (2 sigma^2) - log sigma - log(2 pi) / 2``. With
``sigma = exp(log_std)`` the middle term is just ``log_std``, and the quadratic term is best written as the
square of ``(x - mu) * exp(-log_std)`` (no division, no ``log`` of a tiny number). The dimensions of a diagonal
Gaussian are independent, so the log-likelihood of a whole vector is the sum over the last axis.
"""
import math

import torch

EXERCISE = "1.1"

LOG_2PI = math.log(2 * math.pi)


def gaussian_likelihood(x, mu, log_std):
    """Log-likelihood ``[batch]`` of samples ``x`` ``[batch, dim]`` under N(mu, diag(exp(log_std))^2).

    ``mu`` is ``[batch, dim]``; ``log_std`` is ``[batch, dim]`` or ``[dim]`` (broadcast over the batch).
    """
    standardized = (x - mu) * torch.exp(-log_std)          # (x - mu) / sigma, [batch, dim]
    per_dimension = -0.5 * (standardized ** 2 + 2 * log_std + LOG_2PI)
    return per_dimension.sum(dim=-1)


if __name__ == "__main__":
    from spinup_lite.grade.__main__ import main
    raise SystemExit(main([__file__]))
