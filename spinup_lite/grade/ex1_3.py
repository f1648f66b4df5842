"""Exercise 1.3, TD3's target and losses: inputs, reference and evaluation (run in the grader process).

Every case carries the weights of two independent sets of networks (main and target, built by
:class:`spinup_lite.grade.probes.TD3Networks`), a minibatch, and a *fixed* standard-normal tensor
``epsilon`` that the target policy smoothing must use (noise = ``target_noise * epsilon``), so that the
submission's target can be compared number for number with the reference.
"""
import numpy as np
import torch

from spinup_lite.grade import compare
from spinup_lite.grade.probes import TD3Networks

ATOL, RTOL = 1e-4, 1e-4


def make_case(rng, part, batch=32, obs_dim=3, act_dim=2, hidden_sizes=(16, 16), gamma=0.99, target_noise=0.2,
              noise_clip=0.5, act_limit=1.0, done_fraction=0.3, epsilon_scale=1.0):
    """A random minibatch, random networks and fixed noise for one of ``target``, ``loss_q``, ``loss_pi``."""
    torch_seed = int(rng.integers(1 << 30))
    torch.manual_seed(torch_seed)
    ac = TD3Networks(obs_dim, act_dim, act_limit, list(hidden_sizes))
    ac_targ = TD3Networks(obs_dim, act_dim, act_limit, list(hidden_sizes))
    case = dict(part=part, obs_dim=obs_dim, act_dim=act_dim, hidden_sizes=list(hidden_sizes), gamma=gamma,
                target_noise=target_noise, noise_clip=noise_clip, act_limit=act_limit,
                obs=rng.normal(0, 1, (batch, obs_dim)).astype(np.float32),
                act=rng.uniform(-act_limit, act_limit, (batch, act_dim)).astype(np.float32),
                rew=rng.normal(0, 1, batch).astype(np.float32),
                obs2=rng.normal(0, 1, (batch, obs_dim)).astype(np.float32),
                done=(rng.uniform(size=batch) < done_fraction).astype(np.float32),
                epsilon=(epsilon_scale * rng.normal(0, 1, (batch, act_dim))).astype(np.float32))
    for prefix, net in (("ac.", ac), ("targ.", ac_targ)):
        for key, value in net.state_dict().items():
            case[prefix + key] = value.numpy().copy()
    # The Q loss is checked on its own, against the reference target (so a wrong target costs points once).
    case["target"] = reference_target(case).astype(np.float32)
    return case


def _networks(case, prefix):
    net = TD3Networks(case["obs_dim"], case["act_dim"], case["act_limit"], case["hidden_sizes"])
    net.load_state_dict({k[len(prefix):]: torch.as_tensor(v) for k, v in case.items()
                         if isinstance(k, str) and k.startswith(prefix)})
    return net.double()


def _batch(case):
    return {k: torch.as_tensor(case[k], dtype=torch.float64) for k in ("obs", "act", "rew", "obs2", "done")}


def _target_backup(case):
    """``backup(noise, clip_action=True, combine=torch.min, mask=True) -> [batch] float64 array``: the target
    computed with the case's target networks for a given smoothing noise (the reference and its variants)."""
    targ, data = _networks(case, "targ."), _batch(case)
    limit, gamma = case["act_limit"], case["gamma"]
    r, d, o2 = data["rew"], data["done"], data["obs2"]
    with torch.no_grad():
        mu2 = targ.pi(o2)

    def backup(noise, clip_action=True, combine=torch.min, mask=True):
        with torch.no_grad():
            a2 = mu2 + noise
            if clip_action:
                a2 = torch.clamp(a2, -limit, limit)
            q = combine(targ.q1(o2, a2), targ.q2(o2, a2))
            return (r + gamma * ((1 - d) if mask else 1.0) * q).numpy()

    return backup


def _noise(case):
    """``(sigma * epsilon, its clipped version: the smoothing noise, epsilon)`` as float64 tensors."""
    eps = torch.as_tensor(case["epsilon"], dtype=torch.float64)
    sigma, clip = case["target_noise"], case["noise_clip"]
    return sigma * eps, torch.clamp(sigma * eps, -clip, clip), eps


def target_variants(case):
    """The reference target and known wrong ones, as a dict name -> [batch] float64 array."""
    backup = _target_backup(case)
    scaled, smoothing, eps = _noise(case)
    sigma, clip = case["target_noise"], case["noise_clip"]
    with torch.no_grad():
        return {
            "reference": backup(smoothing),
            "leave out the clipping of the noise to [-noise_clip, noise_clip]": backup(scaled),
            "leave out the clipping of the target action to [-act_limit, act_limit]": backup(smoothing, False),
            "leave out the target policy smoothing noise": backup(torch.zeros_like(eps)),
            "clip epsilon itself before scaling it by target_noise": backup(sigma * torch.clamp(eps, -clip, clip)),
            "use only the first target Q-function": backup(smoothing, combine=lambda a, b: a),
            "take the maximum of the two target Q-values instead of the minimum": backup(smoothing, combine=torch.max),
            "average the two target Q-values instead of taking the minimum":
                backup(smoothing, combine=lambda a, b: (a + b) / 2),
            "forget the (1 - done) mask, so terminal states bootstrap": backup(smoothing, mask=False),
        }


def reference_target(case):
    """The reference target alone (what target_variants calls "reference", without computing the others)."""
    return _target_backup(case)(_noise(case)[1])


def _shape_hint(batch):
    def hint(got):
        if got == (batch, 1):
            return ("Your target has shape [batch, 1]; the Q-functions return shape [batch], so keep everything "
                    "1-D (no unsqueeze / keepdim / view(-1, 1)).")
        if got == (batch, batch):
            return ("Your target has shape [batch, batch]: a [batch, 1] tensor was broadcast against a [batch] "
                    "one, which silently builds an outer sum/product (the bug of exercise 2.2). Check the shapes "
                    "of r, d and the Q-values.")
        return None
    return hint


def evaluate_target(case, meta, arrays):
    return compare.check_against_variants(meta.get("target"), arrays.get("target"), target_variants(case),
                                          "target y = r + gamma (1 - d) min(Q1_targ, Q2_targ)(s', a'(s'))",
                                          atol=ATOL, rtol=RTOL, shape_hint=_shape_hint(case["rew"].shape[0]))


def evaluate_target_no_grad(case, meta, arrays):
    return compare.without_gradient(
        evaluate_target(case, meta, arrays), meta.get("target"),
        "the target carries a gradient (requires_grad=True); compute it under torch.no_grad() so that the Q loss "
        "never trains the target networks")


def _loss_and_grads(case, loss_fn):
    ac, data = _networks(case, "ac."), _batch(case)
    loss = loss_fn(ac, data)
    loss.backward()
    flat = {name: torch.cat([p.grad.reshape(-1) if p.grad is not None else torch.zeros(p.numel(), dtype=torch.float64)
                             for p in getattr(ac, name).parameters()]).numpy()
            for name in ("pi", "q1", "q2")}
    return loss.item(), flat


def evaluate_loss_q(case, meta, arrays):
    y = torch.as_tensor(case["target"], dtype=torch.float64)

    def reference(ac, data):
        q1, q2 = ac.q1(data["obs"], data["act"]), ac.q2(data["obs"], data["act"])
        return ((q1 - y) ** 2).mean() + ((q2 - y) ** 2).mean()

    def mse(q, column=False):
        """mean((q - y)^2); with ``column`` q is treated as [B, 1], which broadcasts to a [B, B] matrix."""
        return ((q[:, None] - y[None, :]) ** 2).mean() if column else ((q - y) ** 2).mean()

    broadcast = ("let Q-values of shape [batch, 1] broadcast against the [batch] target (a [batch, batch] "
                 "matrix of errors)")
    variants = {  # description -> loss as a function of (q1, q2)
        "train only the first Q-function": lambda q1, q2: mse(q1),
        "average the two Q losses instead of adding them": lambda q1, q2: (mse(q1) + mse(q2)) / 2,
        broadcast: lambda q1, q2: mse(q1, True) + mse(q2, True),
        broadcast + " for Q1": lambda q1, q2: mse(q1, True) + mse(q2),
        broadcast + " for Q2": lambda q1, q2: mse(q1) + mse(q2, True),
    }
    expected, grads = _loss_and_grads(case, reference)
    with torch.no_grad():
        ac, data = _networks(case, "ac."), _batch(case)
        q1, q2 = ac.q1(data["obs"], data["act"]), ac.q2(data["obs"], data["act"])
        mistakes = [(text, np.array(loss(q1, q2).item())) for text, loss in variants.items()]
    parts = [compare.check_values(meta.get("loss"), arrays.get("loss"), np.array(expected),
                                  "Q loss, mean((Q1 - y)^2) + mean((Q2 - y)^2)", atol=ATOL, rtol=RTOL,
                                  shape_hint=lambda got: "The loss must be a single number (shape []): take .mean().",
                                  mistakes=mistakes)]
    if parts[0][0]:
        parts += [compare.check_gradient(arrays.get("grad_q1"), grads["q1"], "q1"),
                  compare.check_gradient(arrays.get("grad_q2"), grads["q2"], "q2"),
                  compare.check_gradient(arrays.get("grad_pi"), grads["pi"], "pi")]
    return compare.combine(*parts)


def evaluate_loss_pi(case, meta, arrays):
    def reference(ac, data):
        return -ac.q1(data["obs"], ac.pi(data["obs"])).mean()

    expected, grads = _loss_and_grads(case, reference)
    with torch.no_grad():
        ac, data = _networks(case, "ac."), _batch(case)
        q1_pi, q2_pi = ac.q1(data["obs"], ac.pi(data["obs"])), ac.q2(data["obs"], ac.pi(data["obs"]))
        mistakes = [("forget the minus sign (that would make gradient descent *lower* Q)", np.array(q1_pi.mean().item())),
                    ("use the second Q-function instead of the first", np.array(-q2_pi.mean().item())),
                    ("use min(Q1, Q2) (TD3 uses Q1 only for the policy)",
                     np.array(-torch.min(q1_pi, q2_pi).mean().item()))]
    parts = [compare.check_values(meta.get("loss"), arrays.get("loss"), np.array(expected),
                                  "policy loss, -mean Q1(s, mu(s))", atol=ATOL, rtol=RTOL,
                                  shape_hint=lambda got: "The loss must be a single number (shape []): take .mean().",
                                  mistakes=mistakes)]
    if parts[0][0]:
        parts.append(compare.check_gradient(arrays.get("grad_pi"), grads["pi"], "pi",
                                            missing_hint="the actions must come from ac.pi(obs), not from the batch"))
    return compare.combine(*parts)
