"""Exercise 1.1: the log-likelihood of samples under diagonal Gaussian distributions.

Write :func:`gaussian_likelihood` below, then check your work with the grader::

    python -m spinup_lite.grade exercises/problem_set_1/exercise1_1.py

or run this file (``python exercises/problem_set_1/exercise1_1.py``), which does the same.

A diagonal Gaussian over ``dim`` numbers has a mean vector ``mu`` and a vector of standard deviations
``std = exp(log_std)``; its dimensions are independent, so the log-likelihood of a sample ``x`` is the sum over
the dimensions of the one-dimensional log-densities. The formula is on the exercise page of the book.
"""
import torch

EXERCISE = "1.1"


def gaussian_likelihood(x, mu, log_std):
    """Log-likelihood of each sample under its own diagonal Gaussian.

    Args:
        x (torch.Tensor): samples, shape ``[batch, dim]``.
        mu (torch.Tensor): means, shape ``[batch, dim]``.
        log_std (torch.Tensor): log standard deviations, shape ``[batch, dim]`` or ``[dim]`` (one vector
            shared by the whole batch, as in a PPO policy).

    Returns:
        torch.Tensor of shape ``[batch]``: ``log p(x[i] | mu[i], exp(log_std[i]))`` for each ``i``, computed
        with torch operations only, so that gradients flow back to ``mu`` and ``log_std``.
    """
    #######################
    #                     #
    #   YOUR CODE HERE    #
    #                     #
    #######################
    raise NotImplementedError("gaussian_likelihood is not implemented yet: fill in the body of "
                              "gaussian_likelihood in exercise1_1.py")


if __name__ == "__main__":
    from spinup_lite.grade.__main__ import main
    raise SystemExit(main([__file__]))
