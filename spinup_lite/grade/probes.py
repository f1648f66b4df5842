"""Probes: the code that calls a submission inside the sandbox and records what came back.

Each probe has the signature ``probe(namespace, options, arrays, work_dir) -> (meta, outputs)``:

* ``namespace`` is the submission (a dict of its names),
* ``options`` and ``arrays`` are the check's inputs (see :mod:`spinup_lite.grade.transport`),
* ``meta`` (JSON) describes the returned objects (type, dtype, shape) and ``outputs`` (numpy arrays) holds
  their values, in float64, so that the parent can compare them with the reference.

A probe never judges anything; it only reports. It runs in the child process, after the submission has been
loaded, so nothing here can be trusted to stay unmodified by the submission (the parent does not rely on it).
"""
import numpy as np
import torch
import torch.nn as nn
from gymnasium import spaces


def get_name(namespace, name, kind="function"):
    """The submission's object called ``name``, or a clear error if it has none."""
    if name not in namespace:
        raise NameError("your submission has no %s called %r; keep the name used in the template" % (kind, name))
    return namespace[name]


def describe(value):
    """JSON-able description of a returned value: its type and, for tensors and arrays, dtype and shape."""
    info = dict(type=type(value).__module__ + "." + type(value).__qualname__)
    if isinstance(value, torch.Tensor):
        info.update(type="torch.Tensor", dtype=str(value.dtype), shape=list(value.shape),
                    requires_grad=bool(value.requires_grad))
    elif isinstance(value, np.ndarray):
        info.update(type="numpy.ndarray", dtype=str(value.dtype), shape=list(value.shape))
    elif isinstance(value, (int, float, np.number)):
        info.update(type="number", dtype=type(value).__name__, shape=[])
    return info


def as_float64(value):
    """The values of a tensor, array or number as a float64 numpy array (None if that is impossible)."""
    try:
        if isinstance(value, torch.Tensor):
            return value.detach().to(torch.float64).cpu().numpy()
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, RuntimeError):
        return None


def record(meta, outputs, key, value):
    """Store the description of ``value`` in ``meta[key]`` and its float64 values in ``outputs[key]``."""
    meta[key] = describe(value)
    values = as_float64(value)
    if values is not None:
        outputs[key] = values


# ----------------------------------------------------------------------------------------------------------
# Exercise 1.1: Gaussian log-likelihood
# ----------------------------------------------------------------------------------------------------------

def probe_gaussian_likelihood(namespace, options, arrays, work_dir):
    """Call ``gaussian_likelihood(x, mu, log_std)``; with ``options['gradients']`` also d(sum)/d(mu, log_std)."""
    fn = get_name(namespace, "gaussian_likelihood")
    x = torch.as_tensor(arrays["x"])
    mu = torch.tensor(arrays["mu"], requires_grad=True)
    log_std = torch.tensor(arrays["log_std"], requires_grad=True)
    result = fn(x, mu, log_std)
    meta, outputs = {}, {}
    record(meta, outputs, "result", result)
    if options.get("gradients") and isinstance(result, torch.Tensor) and result.requires_grad:
        grads = torch.autograd.grad(result.sum(), [mu, log_std], allow_unused=True)
        for name, grad in zip(("grad_mu", "grad_log_std"), grads):
            if grad is not None:
                outputs[name] = grad.to(torch.float64).numpy()
    return meta, outputs


# ----------------------------------------------------------------------------------------------------------
# Exercise 1.2: a diagonal Gaussian actor-critic for PPO
# ----------------------------------------------------------------------------------------------------------

def build_ppo_actor_critic(namespace, options):
    """Build the submission's ``ExerciseActorCritic`` for a flat observation space and a Box action space."""
    cls = get_name(namespace, "ExerciseActorCritic", "class")
    obs_space = spaces.Box(-np.inf, np.inf, (options["obs_dim"],), np.float32)
    act_space = spaces.Box(-1.0, 1.0, (options["act_dim"],), np.float32)
    torch.manual_seed(options.get("torch_seed", 0))
    return cls(obs_space, act_space, hidden_sizes=tuple(options["hidden_sizes"]), activation=nn.Tanh)


def probe_ppo_actor_critic(namespace, options, arrays, work_dir):
    """One part of the actor-critic's interface, chosen by ``options['part']``.

    Parts: ``log_std`` (the parameter), ``log_prob`` (``pi(obs, act)``: distribution mean/stddev, log-probs
    and their gradient with respect to ``log_std``), ``step`` (``step(obs)`` and ``act(obs, True)``).
    """
    ac = build_ppo_actor_critic(namespace, options)
    part = options["part"]
    meta, outputs = {}, {}
    actor = getattr(ac, "pi", None)
    if not isinstance(actor, nn.Module):
        raise AttributeError("the actor-critic needs an actor module in the attribute `pi`, got %r"
                             % type(actor).__name__)
    log_std = getattr(actor, "log_std", None)
    meta["log_std"] = describe(log_std)
    meta["log_std_is_parameter"] = isinstance(log_std, nn.Parameter)
    meta["log_std_is_trained"] = any(p is log_std for p in ac.parameters())
    if isinstance(log_std, torch.Tensor):
        outputs["log_std"] = as_float64(log_std)
    if part == "log_std":
        return meta, outputs

    obs, act = torch.as_tensor(arrays["obs"]), torch.as_tensor(arrays["act"])
    if part == "log_prob":
        returned = ac.pi(obs, act)
        if not (isinstance(returned, tuple) and len(returned) == 2):
            raise TypeError("ac.pi(obs, act) must return a pair (distribution, log-probabilities), got %s"
                            % type(returned).__name__)
        pi, logp = returned
        record(meta, outputs, "logp", logp)
        record(meta, outputs, "mean", pi.mean)
        record(meta, outputs, "std", pi.stddev)
        other_pi, _ = ac.pi(torch.as_tensor(arrays["obs_other"]))
        record(meta, outputs, "mean_other", other_pi.mean)
        record(meta, outputs, "std_other", other_pi.stddev)
        if isinstance(logp, torch.Tensor) and logp.requires_grad and isinstance(log_std, torch.Tensor) \
                and log_std.requires_grad:
            (grad,) = torch.autograd.grad(logp.sum(), [log_std], allow_unused=True)
            if grad is not None:
                outputs["grad_log_std"] = grad.to(torch.float64).numpy()
        return meta, outputs

    if part == "step":
        returned = ac.step(obs[0])
        if not (isinstance(returned, tuple) and len(returned) == 3):
            raise TypeError("ac.step(obs) must return a triple (action, value, log-probability), got %s"
                            % type(returned).__name__)
        for key, value in zip(("step_action", "step_value", "step_logp"), returned):
            record(meta, outputs, key, value)
        record(meta, outputs, "act_deterministic", ac.act(obs, deterministic=True))
        pi, _ = ac.pi(obs)
        record(meta, outputs, "mean", pi.mean)
        return meta, outputs
    raise ValueError("unknown part %r" % part)


def probe_ppo_training(namespace, options, arrays, work_dir):
    """Train the submission's actor-critic with ``spinup_lite.ppo``; return AverageEpRet of every epoch."""
    import os

    import gymnasium as gym

    from spinup_lite import ppo

    cls = get_name(namespace, "ExerciseActorCritic", "class")
    env_id = options["env_id"]
    output_dir = os.path.join(work_dir, "ppo")
    ppo(lambda: gym.make(env_id), actor_critic=cls, ac_kwargs=dict(hidden_sizes=tuple(options["hidden_sizes"])),
        seed=options["seed"], steps_per_epoch=options["steps_per_epoch"], epochs=options["epochs"],
        logger_kwargs=dict(output_dir=output_dir))
    with open(os.path.join(output_dir, "progress.txt")) as f:
        header = f.readline().rstrip("\n").split("\t")
        rows = [line.rstrip("\n").split("\t") for line in f if line.strip()]
    column = header.index("AverageEpRet")
    return dict(epochs=len(rows)), dict(average_ep_ret=np.array([float(row[column]) for row in rows]))


# ----------------------------------------------------------------------------------------------------------
# Exercise 1.3: TD3's target and losses
# ----------------------------------------------------------------------------------------------------------

class TD3Networks(nn.Module):
    """The networks the 1.3 checks use: a deterministic actor ``pi`` and two Q-functions ``q1``, ``q2``.

    The same interface as TD3's actor-critic (``pi(obs) -> [B, act_dim]`` within ``[-act_limit, act_limit]``,
    ``q1(obs, act) -> [B]``, ``q2(obs, act) -> [B]``), built from DDPG's parts so that the grader does not
    depend on any one TD3 implementation.
    """

    def __init__(self, obs_dim, act_dim, act_limit, hidden_sizes):
        super().__init__()
        from spinup_lite.algos.ddpg import core as ddpg_core
        self.pi = ddpg_core.MLPActor(obs_dim, act_dim, hidden_sizes, nn.ReLU, np.full(act_dim, act_limit))
        self.q1 = ddpg_core.MLPQFunction(obs_dim, act_dim, hidden_sizes, nn.ReLU)
        self.q2 = ddpg_core.MLPQFunction(obs_dim, act_dim, hidden_sizes, nn.ReLU)


def td3_networks_from_arrays(options, arrays, prefix):
    """Rebuild the main (``prefix='ac.'``) or target (``'targ.'``) networks from the weights in ``arrays``."""
    net = TD3Networks(options["obs_dim"], options["act_dim"], options["act_limit"], options["hidden_sizes"])
    state = {key[len(prefix):]: torch.as_tensor(value) for key, value in arrays.items() if key.startswith(prefix)}
    net.load_state_dict(state)
    return net


def td3_batch(arrays):
    """The check's minibatch, as ``ReplayBuffer.sample_batch`` would give it (float32 tensors)."""
    return {key: torch.as_tensor(arrays[key]) for key in ("obs", "act", "rew", "obs2", "done")}


def probe_td3(namespace, options, arrays, work_dir):
    """Call one of ``compute_target``, ``compute_loss_q``, ``compute_loss_pi`` (``options['part']``).

    Records the value and, for the losses, the gradients of every parameter of the networks they should
    train (flattened per network), so that the parent can tell *which* networks a loss reaches.
    """
    ac = td3_networks_from_arrays(options, arrays, "ac.")
    ac_targ = td3_networks_from_arrays(options, arrays, "targ.")
    for p in ac_targ.parameters():
        p.requires_grad = False
    data = td3_batch(arrays)
    meta, outputs = {}, {}
    part = options["part"]
    if part == "target":
        for p in ac_targ.parameters():
            # Give the target networks gradients for this one call, so that a target built *with* a graph
            # is noticed (the real training loop freezes them, which would hide the mistake).
            p.requires_grad = True
        fn = get_name(namespace, "compute_target")
        target = fn(ac_targ, data, options["gamma"], options["target_noise"], options["noise_clip"],
                    options["act_limit"], torch.as_tensor(arrays["epsilon"]))
        record(meta, outputs, "target", target)
        return meta, outputs
    if part == "loss_q":
        fn = get_name(namespace, "compute_loss_q")
        returned = fn(ac, data, torch.as_tensor(arrays["target"]))
        loss = returned[0] if isinstance(returned, tuple) else returned
        modules = dict(q1=ac.q1, q2=ac.q2, pi=ac.pi)
    elif part == "loss_pi":
        fn = get_name(namespace, "compute_loss_pi")
        loss = fn(ac, data)
        modules = dict(pi=ac.pi, q1=ac.q1, q2=ac.q2)
    else:
        raise ValueError("unknown part %r" % part)
    record(meta, outputs, "loss", loss)
    if isinstance(loss, torch.Tensor) and loss.requires_grad and loss.numel() == 1:
        loss.backward()
        for name, module in modules.items():
            grads = [p.grad.reshape(-1) if p.grad is not None else torch.zeros(p.numel()) for p in module.parameters()]
            outputs["grad_" + name] = torch.cat(grads).to(torch.float64).numpy()
    return meta, outputs


# ----------------------------------------------------------------------------------------------------------
# Exercise 3.1: the Double DQN target
# ----------------------------------------------------------------------------------------------------------

def probe_double_dqn_target(namespace, options, arrays, work_dir):
    """Call ``double_dqn_target(rew, done, q_next_online, q_next_target, gamma)``.

    The two Q tables require gradients, as they do when they come straight out of the networks, so that a
    target built with a graph is noticed. The inputs are recorded again afterwards, to catch in-place changes.
    """
    fn = get_name(namespace, "double_dqn_target")
    inputs = dict(rew=torch.as_tensor(arrays["rew"]), done=torch.as_tensor(arrays["done"]),
                  q_next_online=torch.tensor(arrays["q_next_online"], requires_grad=True),
                  q_next_target=torch.tensor(arrays["q_next_target"], requires_grad=True))
    target = fn(inputs["rew"], inputs["done"], inputs["q_next_online"], inputs["q_next_target"], options["gamma"])
    meta, outputs = {}, {}
    record(meta, outputs, "target", target)
    for name, value in inputs.items():
        outputs["after_" + name] = value.detach().to(torch.float64).numpy()
    return meta, outputs


PROBES = {
    "gaussian_likelihood": probe_gaussian_likelihood,
    "ppo_actor_critic": probe_ppo_actor_critic,
    "ppo_training": probe_ppo_training,
    "td3": probe_td3,
    "double_dqn_target": probe_double_dqn_target,
}
