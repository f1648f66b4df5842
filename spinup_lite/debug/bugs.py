"""Switches that put one well-known bug back into the algorithms, for the debugging atlas.

Each switch reproduces a mistake that people really make when they write these algorithms, at the very
line of ``spinup_lite`` where the mistake would be. The algorithms read a switch with a one-line hook,
``if bugs.on("advantage_sign_flipped"): adv = -adv``, so they still read like their pseudocode; with no
switch on (the default) every hook is a no-op and the code computes exactly what it computes without them.

A switch is turned on only by its exact name, in one of two ways:

* the environment variable ``SPINUP_LITE_BUGS=name,name`` (it reaches the training subprocesses that
  ``python -m spinup_lite.run`` starts);
* ``with bugs.switched_on("name", ...):`` around a training call in Python (``spinup_lite.book.train_once``
  takes ``bugs=(...)`` and does this for a page's run).

An unknown name is a :class:`~spinup_lite.utils.errors.UserError` (one line, listing the known names), so a
typo never trains a healthy run that its author believes is bugged, or the other way round.

The switches (name: the bug; which algorithms read it; the one-line fix):

* ``advantage_sign_flipped``: the policy gradient ascends ``-A`` (VPG, TRPO, PPO). Fix: ``adv``, not ``-adv``.
* ``advantage_not_normalized``: advantages go to the loss raw, without mean 0 and standard deviation 1
  (VPG, TRPO, PPO). Fix: ``(adv - mean) / (std + 1e-8)``.
* ``learning_rate_x100``: the policy's learning rate is 100 times too large (VPG, PPO). Fix: ``pi_lr``.
* ``truncation_as_terminal``: a time-limit cut is treated like a real end, so nothing is bootstrapped after
  it (VPG, TRPO, PPO, DDPG, TD3, SAC). Fix: ``done = terminated``, not ``terminated or truncated``.
* ``done_ignored``: real terminal states are bootstrapped as if the episode went on (VPG, TRPO, PPO, DDPG, TD3, SAC).
  Fix: multiply the bootstrap by ``(1 - done)``.
* ``target_network_frozen``: the target networks keep their initial weights (DDPG, TD3, SAC, and DQN when it
  averages with ``polyak``; its periodic hard copy is not hooked). Fix: call
  the polyak update after every gradient step.
* ``q_not_squeezed``: the Q-networks return ``[B, 1]``, which broadcasts against the ``[B]`` target into a
  ``[B, B]`` loss (DDPG, TD3, SAC): exercise 2.2's bug. It also switches the shape guard off, as
  ``SPINUP_LITE_SHAPE_CHECKS=0`` does, since the guard would stop it at once. Fix: ``.squeeze(-1)``.
* ``log_std_unclamped``: SAC's log standard deviation is not clipped to ``[LOG_STD_MIN, LOG_STD_MAX]``
  (SAC). Fix: ``torch.clamp(log_std, LOG_STD_MIN, LOG_STD_MAX)``.
* ``observations_float64``: on-policy rollouts hand the networks float64 observations (VPG, TRPO, PPO); this
  one is loud (PyTorch refuses to multiply float64 by float32 weights). Fix: ``dtype=torch.float32``.
"""
import contextlib
import os

from spinup_lite.utils.errors import UserError

ENV_VARIABLE = "SPINUP_LITE_BUGS"

# name -> (what goes wrong, the line that fixes it, as code). The order is the atlas's.
BUGS = {
    "advantage_sign_flipped": ("the policy gradient uses -A instead of A", "loss_pi = -(logp * adv).mean()"),
    "advantage_not_normalized": ("advantages reach the loss without being normalised",
                                 "adv = (adv - mean) / (std + 1e-8)"),
    "learning_rate_x100": ("the policy's learning rate is 100 times too large",
                           "pi_optimizer = Adam(ac.pi.parameters(), lr=pi_lr)"),
    "truncation_as_terminal": ("a time-limit cut is treated as a terminal state", "done = terminated"),
    "done_ignored": ("terminal states are bootstrapped as if the episode went on",
                     "backup = r + gamma * (1 - done) * q_targ"),
    "target_network_frozen": ("the target networks never move from their initial weights",
                              "polyak_update(params, targ_params, polyak)"),
    "q_not_squeezed": ("Q-values [B, 1] broadcast against targets [B] into a [B, B] loss",
                       "q = q_net(torch.cat([obs, act], dim=-1)).squeeze(-1)"),
    "log_std_unclamped": ("SAC's log-std is not clipped",
                          "log_std = torch.clamp(log_std, LOG_STD_MIN, LOG_STD_MAX)"),
    "observations_float64": ("the networks receive float64 observations",
                             "obs = torch.as_tensor(obs, dtype=torch.float32)"),
}

_switched_on = set()       # names enabled from Python (switched_on); the environment variable adds to them
_parsed = ("", frozenset())  # (the variable's last value, its names): parse once, not at every hook call


def check_names(names, source="bugs=..."):
    """Return ``names`` (an iterable of str) as a frozenset, or raise UserError for a name that is not a bug.

    ``source`` says where the names came from, for the message (e.g. ``SPINUP_LITE_BUGS``).
    """
    names = frozenset(name.strip() for name in names if name.strip())
    unknown = sorted(names - set(BUGS))
    if unknown:
        raise UserError("unknown bug switch %s (from %s); the known ones are %s (see spinup_lite.debug.bugs)"
                        % (", ".join(map(repr, unknown)), source, ", ".join(BUGS)))
    return names


def from_environment():
    """The names in ``SPINUP_LITE_BUGS`` (comma-separated), checked; an empty set when it is unset."""
    global _parsed
    raw = os.environ.get(ENV_VARIABLE, "")
    if raw != _parsed[0]:
        _parsed = (raw, check_names(raw.split(","), ENV_VARIABLE))
    return _parsed[1]


def active():
    """Every bug switched on now, from Python or from the environment (a frozenset of names)."""
    return frozenset(_switched_on) | from_environment()


def on(name):
    """True if the bug ``name`` is switched on. The algorithms' hooks call this; ``name`` must be known."""
    if name not in BUGS:
        raise KeyError("no bug switch named %r" % (name,))   # a typo in a hook is a programming error
    return name in _switched_on or name in from_environment()


@contextlib.contextmanager
def switched_on(*names):
    """Switch the bugs ``names`` on inside the block (and back off after it), e.g. around a training call."""
    names = check_names(names)
    added = names - _switched_on
    _switched_on.update(added)
    try:
        yield
    finally:
        _switched_on.difference_update(added)


def shape_checks_off():
    """True when the losses' shape guard must let a wrong shape through: ``SPINUP_LITE_SHAPE_CHECKS=0``
    (exercise 2.2) or the ``q_not_squeezed`` bug, whose whole point is that nothing catches it."""
    return os.environ.get("SPINUP_LITE_SHAPE_CHECKS", "1") == "0" or on("q_not_squeezed")
