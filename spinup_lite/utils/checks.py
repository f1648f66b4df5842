"""Checks of a training call that need nothing but its arguments and the environment's spaces.

They run in two places, so that a mistake costs one line and nothing else:

* every training function calls :func:`check_arguments` first thing (for calls from Python);
* the launcher calls :func:`check_training_call` for every run of a grid *before* it creates a run folder
  or prints a banner (``--epochs 0``, or SAC given CartPole's discrete actions, leave nothing behind).

The rules are one table per kind of value, keyed by argument name: an argument means the same thing in every
algorithm that has it (``epochs`` in PPO and in SAC), and a training function is checked only on the
arguments it takes. An argument whose default is None (``update_every``) may also be None, and so may those of
``NONE_ALLOWED`` (``max_grad_norm=None`` turns clipping off).
"""
import math
import numbers

from spinup_lite.utils.errors import UserError
from spinup_lite.utils.space_checks import check_spaces

# Whole numbers, with the smallest value each may take.
COUNTS = dict(
    epochs=1, steps_per_epoch=1, max_ep_len=1, save_freq=1,
    train_pi_iters=0, train_v_iters=0,        # 0 is allowed: an exercise trains PPO without a value function
    num_envs=1, minibatch_size=1, update_epochs=1,
    cg_iters=1, backtrack_iters=1, policy_delay=1,
    replay_size=1, batch_size=1, update_every=1, start_steps=0, update_after=0, num_test_episodes=0,
    learning_starts=0, train_every=1, gradient_steps=1, target_update_every=1, eps_decay_steps=0, n_step=1,
)
# Real numbers in an interval: (low, high, whether low itself is allowed, whether high is allowed).
INTERVALS = dict(
    gamma=(0.0, 1.0, True, True), lam=(0.0, 1.0, True, True), polyak=(0.0, 1.0, True, True),
    backtrack_coeff=(0.0, 1.0, False, False),
    pi_lr=(0.0, math.inf, False, False), vf_lr=(0.0, math.inf, False, False), q_lr=(0.0, math.inf, False, False),
    lr=(0.0, math.inf, False, False), clip_ratio=(0.0, math.inf, False, False),
    target_kl=(0.0, math.inf, False, False), delta=(0.0, math.inf, False, False),
    act_noise=(0.0, math.inf, True, False), target_noise=(0.0, math.inf, True, False),
    noise_clip=(0.0, math.inf, True, False), damping_coeff=(0.0, math.inf, True, False),
    alpha=(0.0, math.inf, True, False),
    eps_start=(0.0, 1.0, True, True), eps_end=(0.0, 1.0, True, True), max_grad_norm=(0.0, math.inf, False, False),
)
# Arguments that take one of a few words instead of (or besides) a number.
WORDS = dict(algo=("trpo", "npg"), alpha=("auto",), loss=("huber", "mse"))
# Arguments that may be None although their default is not (None switches the feature off).
NONE_ALLOWED = ("max_grad_norm",)

ON_POLICY = ("vpg", "trpo", "ppo")
OFF_POLICY = ("ddpg", "td3", "sac", "dqn")


def _is_whole(value):
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def _is_real(value):
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


def _interval_text(low, high, low_in, high_in):
    if high == math.inf:
        return "a number %s %g" % (">=" if low_in else ">", low)
    return "a number %s %g and %s %g" % (">=" if low_in else ">", low, "<=" if high_in else "<", high)


def check_value(name, value, allow_none=False):
    """Raise UserError if ``value`` is not a possible value of the training argument ``name``.

    Names not in the tables are not checked. Returns nothing.
    """
    if value is None and allow_none:
        return
    words = WORDS.get(name, ())
    if isinstance(value, str) and value in words:
        return
    choices = " or ".join(repr(word) for word in words)
    if name in COUNTS:
        smallest = COUNTS[name]
        if not (_is_whole(value) and value >= smallest):
            raise UserError("%s must be a whole number >= %d%s, got %r" % (
                name, smallest, " or None" if allow_none else "", value))
    elif name in INTERVALS:
        low, high, low_in, high_in = INTERVALS[name]
        inside = _is_real(value) and (low < value or (low_in and value == low)) and (
            value < high or (high_in and value == high))
        if not inside:
            raise UserError("%s must be %s%s%s, got %r" % (
                name, _interval_text(low, high, low_in, high_in), " or " + choices if choices else "",
                " or None" if allow_none else "", value))
    elif words:
        raise UserError("%s must be %s, got %r" % (name, choices, value))


def check_epoch_split(name, steps_per_epoch, num_procs, num_envs=1):
    """Raise UserError unless an on-policy epoch splits into whole shares: per process, then per environment.

    Args:
        name (str): the training function's name, which starts the message.
        steps_per_epoch (int): the epoch's total number of steps.
        num_procs (int): processes that share the epoch.
        num_envs (int): environments each process steps side by side.
    """
    local_steps = steps_per_epoch // num_procs
    if local_steps < 1:
        raise UserError("%s: steps_per_epoch=%d is smaller than the number of processes (%d); use more steps "
                        "per epoch or fewer processes" % (name, steps_per_epoch, num_procs))
    if local_steps % num_envs:
        raise UserError("%s: steps_per_epoch=%d gives each of the %d process(es) %d steps, which num_envs=%d "
                        "environments cannot split evenly; use a steps_per_epoch divisible by %d"
                        % (name, steps_per_epoch, num_procs, local_steps, num_envs, num_procs * num_envs))


def check_arguments(fn, arguments):
    """Check the arguments of a call of the training function ``fn`` against the tables above.

    Typical use, the first line of a training function: ``check_arguments(ppo, locals())``.

    Args:
        fn (callable): the training function (its name prefixes the message; its defaults say which
            arguments may be None).
        arguments (dict): argument name -> value; names ``fn`` does not take, or that the tables do not
            know, are ignored.

    Raises:
        UserError: ``"<fn>: <argument> must be ..., got ..."``, or a ``SPINUP_LITE_BUGS`` that names no
        bug switch (checked here, before anything is built, rather than at the first hook that reads it).
    """
    import inspect

    from spinup_lite.debug import bugs

    bugs.from_environment()
    parameters = inspect.signature(fn).parameters
    for name, value in arguments.items():
        if name not in parameters:
            continue
        try:
            check_value(name, value, allow_none=parameters[name].default is None or name in NONE_ALLOWED)
        except UserError as err:
            raise UserError("%s: %s" % (fn.__name__, err))
    if "num_envs" in parameters and "steps_per_epoch" in parameters:
        from spinup_lite.utils import parallel

        def value(name):
            return arguments.get(name, parameters[name].default)

        check_epoch_split(fn.__name__, value("steps_per_epoch"), parallel.num_procs(), value("num_envs"))
    if "minibatch_size" in parameters and "update_epochs" in parameters:
        given = [arguments.get(name, parameters[name].default) is not None
                 for name in ("minibatch_size", "update_epochs")]
        if given[0] != given[1]:
            raise UserError("%s: minibatch_size and update_epochs go together: give both (e.g. minibatch_size=64, "
                            "update_epochs=10) or neither (full-batch steps)" % fn.__name__)


_spaces_of_env = {}


def env_spaces(env_id):
    """``(observation_space, action_space)`` of ``gymnasium.make(env_id)``, made once per process."""
    if env_id not in _spaces_of_env:
        import gymnasium as gym

        try:
            env = gym.make(env_id)
        except Exception as err:  # noqa: BLE001 - whatever stops gym.make here would stop the run as well
            message = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
            raise UserError("cannot make the environment %s (%s)" % (env_id, message))
        _spaces_of_env[env_id] = (env.observation_space, env.action_space)
        env.close()
    return _spaces_of_env[env_id]


def is_spinup_algorithm(fn):
    """True for the training functions of spinup_lite (not for a function of your own)."""
    return (getattr(fn, "__name__", None) in ON_POLICY + OFF_POLICY and
            getattr(fn, "__module__", "").startswith("spinup_lite.algos."))


def check_training_call(fn, kwargs, num_cpu=1):
    """What the launcher checks before it starts a run of ``fn(**kwargs)`` in ``num_cpu`` processes:
    the arguments, the number of processes, then the environment's spaces.

    Only spinup_lite's own training functions are checked. With ``env_name`` among the kwargs the
    environment is made once (in this process) to look at its spaces.

    Raises:
        UserError: the call would fail at once.
    """
    if not is_spinup_algorithm(fn):
        return
    check_arguments(fn, kwargs)
    import inspect

    name = fn.__name__
    if name in OFF_POLICY and num_cpu > 1:
        raise UserError("%s runs in one process, so it cannot use %d; only %s can use several"
                        % (name, num_cpu, ", ".join(ON_POLICY)))
    parameters = inspect.signature(fn).parameters
    if name in ON_POLICY:
        check_epoch_split(name, kwargs.get("steps_per_epoch", parameters["steps_per_epoch"].default), num_cpu,
                          kwargs.get("num_envs", parameters["num_envs"].default))
    env_name = kwargs.get("env_name")
    if isinstance(env_name, str):
        observation_space, action_space = env_spaces(env_name)
        default = "actor_critic" not in kwargs
        check_spaces(fn.__name__, observation_space, action_space, default_actor_critic=default)
