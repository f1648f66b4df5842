"""Exercise 1.2, a diagonal Gaussian actor-critic for PPO: inputs and evaluation (run in the grader).

The structural checks look at what the submission's ``ExerciseActorCritic`` returns for random observations
and actions, and check it against the definition of a diagonal Gaussian policy with a state-independent
``log_std`` parameter. The training check runs ``spinup_lite.ppo`` with it and applies the exercise's
criterion to the learning curve.
"""
import math

import numpy as np

from spinup_lite.grade import compare

# The criterion of the exercise (as in Spinning Up): 20 epochs of 4000 steps on InvertedPendulum, then the
# mean AverageEpRet of the last 5 epochs must exceed 500, or one of those last 5 epochs must reach the
# maximum, 1000 (a 1000 reached earlier and then lost does not count).
TRAINING = dict(env_id="InvertedPendulum-v5", epochs=20, steps_per_epoch=4000, hidden_sizes=[64, 64], seed=0)
MEAN_OF_LAST, MEAN_THRESHOLD, MAX_RETURN = 5, 500.0, 1000.0


def make_case(rng, obs_dim, act_dim, batch, part, hidden_sizes=(32, 32)):
    """Random observations and actions for one part of the interface (see ``probes.probe_ppo_actor_critic``)."""
    return dict(obs=rng.normal(0, 1, (batch, obs_dim)).astype(np.float32),
                obs_other=rng.normal(0, 3, (batch, obs_dim)).astype(np.float32),
                act=rng.normal(0, 1, (batch, act_dim)).astype(np.float32),
                obs_dim=obs_dim, act_dim=act_dim, part=part, hidden_sizes=list(hidden_sizes),
                torch_seed=int(rng.integers(1 << 30)))


def gaussian_logpdf(x, mean, std):
    """Log-density of a diagonal Gaussian, summed over the last axis (numpy, float64)."""
    return (-0.5 * ((x - mean) / std) ** 2 - np.log(std) - 0.5 * math.log(2 * math.pi)).sum(-1)


def evaluate_log_std(case, meta, arrays):
    act_dim = case["act_dim"]
    info = meta.get("log_std", {})
    if info.get("type") != "torch.Tensor":
        return False, ("the actor (ac.pi) needs an attribute `log_std` holding an nn.Parameter of shape [%d], "
                       "got %s" % (act_dim, info.get("type", "nothing")))
    if tuple(info["shape"]) != (act_dim,):
        return False, ("ac.pi.log_std: expected shape [%d] (one log-std per action dimension, the same for "
                       "every state), got %s" % (act_dim, compare.fmt_shape(info["shape"])))
    if not meta["log_std_is_parameter"] or not meta["log_std_is_trained"]:
        return False, ("ac.pi.log_std must be an nn.Parameter registered on the module (so that it is in "
                       "ac.parameters() and the optimizer trains it); wrap it in nn.Parameter(...)")
    return True, "ac.pi.log_std is a trainable parameter of shape [%d] (initial values %s)" % (
        act_dim, np.array2string(arrays["log_std"], precision=3))


def _distribution_parts(case, meta, arrays):
    """Check the distribution's mean and stddev shapes; return (passed, message, mean, std)."""
    batch, act_dim = case["act"].shape
    for key in ("mean", "std"):
        passed, message = compare.check_values(meta.get(key), arrays.get(key), np.zeros((batch, act_dim)),
                                               "pi.%s" % ("mean" if key == "mean" else "stddev"), atol=np.inf)
        if not passed:
            return False, message + "\n(ac.pi(obs) should return a torch distribution over whole actions)", None, None
    return True, "", arrays["mean"], arrays["std"]


def evaluate_log_prob(case, meta, arrays):
    if "log_std" not in arrays or tuple(arrays["log_std"].shape) != (case["act_dim"],):
        return evaluate_log_std(case, meta, arrays)     # without a usable log_std nothing below makes sense
    passed, message, mean, std = _distribution_parts(case, meta, arrays)
    if not passed:
        return False, message
    act = case["act"].astype(np.float64)
    batch, act_dim = act.shape
    expected_std = np.broadcast_to(np.exp(arrays["log_std"]), (batch, act_dim))
    hint = None
    if meta.get("logp", {}).get("shape") == [batch, act_dim]:
        hint = "Sum the log-probabilities over the action dimensions (e.g. Normal(...).log_prob(act).sum(-1))."
    parts = [
        compare.check_values(meta.get("std"), std, expected_std, "pi.stddev (should be exp(log_std))",
                             atol=1e-5, rtol=1e-5),
        compare.check_values(meta.get("logp"), arrays.get("logp"), gaussian_logpdf(act, mean, std),
                             "log-probabilities of the given actions", atol=1e-4, rtol=1e-5,
                             shape_hint=lambda got: hint,
                             mistakes=[("forget to sum over the action dimensions (took the mean)",
                                        gaussian_logpdf(act, mean, std) / act_dim)]),
    ]
    if "grad_log_std" not in arrays:
        parts.append((False, "no gradient of the log-probabilities reached log_std (did you detach it, or use "
                             "a constant standard deviation?)"))
    else:
        # d/d(log_std_j) of sum_b log N(a_bj; mu_bj, exp(log_std_j)) = sum_b ((a_bj - mu_bj)^2 / std_j^2 - 1)
        expected_grad = (((act - mean) / expected_std) ** 2 - 1).sum(0)
        parts.append(compare.check_gradient(arrays["grad_log_std"], expected_grad, "log_std", rtol=1e-3))
    return compare.combine(*parts)


def evaluate_state_dependence(case, meta, arrays):
    passed, message = evaluate_log_prob(case, meta, arrays)
    if not passed:
        return False, message
    if meta.get("std_other", {}).get("shape") != list(arrays["std"].shape) or \
            not compare.close(arrays["std_other"], arrays["std"], 1e-6, 1e-6):
        return False, "the standard deviation changed with the observation; it must be exp(log_std) for every state"
    if meta.get("mean_other", {}).get("shape") != list(arrays["mean"].shape) or \
            compare.close(arrays["mean_other"], arrays["mean"], 1e-6, 1e-6):
        return False, "the mean did not change with the observation; it should be the output of an MLP of obs"
    return True, "the mean depends on the observation and the standard deviation does not"


def evaluate_step(case, meta, arrays):
    act_dim = case["act_dim"]
    action, value, logp = meta.get("step_action"), meta.get("step_value"), meta.get("step_logp")
    problems = []
    if action.get("type") != "numpy.ndarray" or tuple(action.get("shape", ())) != (act_dim,):
        problems.append("step(obs) should return the action as a numpy array of shape [%d], got %s %s"
                        % (act_dim, action.get("type"), compare.fmt_shape(action.get("shape", []))))
    for name, info in (("value", value), ("log-probability", logp)):
        if info.get("type") != "numpy.ndarray" or info.get("shape") != []:
            problems.append("step(obs) should return the %s as a 0-d numpy array (shape []), got %s %s"
                            % (name, info.get("type"), compare.fmt_shape(info.get("shape", []))))
    if problems:
        return False, "\n".join(problems)
    return compare.check_values(meta.get("act_deterministic"), arrays.get("act_deterministic"), arrays["mean"],
                                "act(obs, deterministic=True) (should be the mean action)", atol=1e-5, rtol=1e-5,
                                expect_type="numpy.ndarray", dtype=None)


def make_training_case(rng):
    return dict(TRAINING)


def training_passes(returns):
    """The exercise's criterion on the AverageEpRet of every epoch: ``(passed, mean of last 5, best of last 5)``."""
    last = np.asarray(returns, dtype=np.float64)[-MEAN_OF_LAST:]
    mean_last, best_last = float(last.mean()), float(last.max())
    return bool(mean_last > MEAN_THRESHOLD or best_last >= MAX_RETURN), mean_last, best_last


def evaluate_training(case, meta, arrays):
    returns = arrays.get("average_ep_ret")
    if returns is None or returns.ndim != 1 or returns.size < MEAN_OF_LAST:
        return False, "training did not log enough epochs to judge (%s)" % (None if returns is None else returns.size)
    passed, mean_last, best_last = training_passes(returns)
    summary = ("%s, %d epochs x %d steps: over the last %d epochs, mean AverageEpRet %.1f (needs > %g) and best "
               "epoch %.1f (or reaching %g)" % (case["env_id"], case["epochs"], case["steps_per_epoch"], MEAN_OF_LAST,
                                              mean_last, MEAN_THRESHOLD, best_last, MAX_RETURN))
    return passed, summary + ("" if passed else "\nThe policy did not learn well enough; compare with the "
                              "solution's learning curve and check the log-probabilities.")
