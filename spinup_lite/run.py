"""The command line: train an algorithm, watch a trained agent, or plot results.

    python -m spinup_lite.run ALGO --env ENV_ID [--kwarg value ...]     train (a grid if flags have several values)
    python -m spinup_lite.run --resume RUN_DIR [--epochs N]             continue a run from its last checkpoint
    python -m spinup_lite.run test_policy RUN_DIR [...]                 watch a trained agent
    python -m spinup_lite.run plot DIR [DIR ...] [...]                  plot learning curves

Every keyword argument of the algorithm is a flag (``--gamma 0.999``). Several values make a grid that runs
one experiment per combination, in sequence (``--seed 0 10 20 --clip_ratio 0.1 0.2`` is six runs). A
shorthand for run names can follow a flag in brackets (``--hid[h] [32,32] [64,32]``), ``--key:sub value``
sets one entry of a dict argument (``--ac_kwargs:hidden_sizes [32,32]``), and values are read by
:func:`spinup_lite.utils.safe_eval.safe_eval`: literals and torch.nn activation classes, never code.
"""
import signal

if __name__ == "__main__" and hasattr(signal, "pthread_sigmask"):
    # Hold a Ctrl-C back while this module loads: from its first line, main() answers it with one line.
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})

import difflib  # noqa: E402 - after the line above on purpose
import importlib
import importlib.util
import inspect
import os.path as osp
import re
import shlex
import sys

import spinup_lite
from spinup_lite.debug import bugs
from spinup_lite.utils import interrupts
from spinup_lite.utils.checks import NONE_ALLOWED
from spinup_lite.utils.errors import UserError
from spinup_lite.utils.run_lock import check_not_locked
from spinup_lite.utils.run_utils import (ExperimentFailed, ExperimentGrid, call_experiment, read_launch_file,
                                         run_state)
from spinup_lite.utils.safe_eval import safe_eval
from spinup_lite.utils.static_signature import read_parameters

ALGORITHMS = tuple(spinup_lite.ALGOS)
# Algorithms that can split their work over several processes (--cpu N). The off-policy ones (ddpg, td3,
# sac, dqn) keep one replay buffer and update after every few steps, so they run in a single process.
PARALLEL_ALGORITHMS = ("vpg", "trpo", "ppo")
# Words an argument accepts in place of a value of its default's type (sac's alpha is a number, or 'auto'
# to tune it automatically).
NAMED_VALUES = {"sac": {"alpha": ("auto",)}}
SUBCOMMANDS = {"test_policy": "spinup_lite.utils.test_policy", "plot": "spinup_lite.utils.plot"}

# Short flags and the keys they stand for.
FLAG_ALIASES = {
    "env": "env_name",
    "hid": "ac_kwargs:hidden_sizes",
    "act": "ac_kwargs:activation",
    "cpu": "num_cpu",
    "dt": "datestamp",
}
# Flags that configure the launch rather than the algorithm; each takes one value (the switches none).
CONFIG_FLAGS = ("num_cpu", "exp_name", "data_dir", "datestamp", "incremental")
# Arguments that the launcher fills in itself.
LAUNCHER_FILLED = {
    "env_fn": "give the environment with --env ENV_ID (env_fn can only be passed from a Python script)",
    "logger_kwargs": "the launcher sets it; choose the folder with --exp_name and --data_dir",
}

_FLAG_PATTERN = re.compile(r"^--(?P<name>[A-Za-z_][A-Za-z0-9_]*(?::[A-Za-z_][A-Za-z0-9_]*)*)"
                           r"(?:\[(?P<shorthand>[A-Za-z0-9_\-]*)\])?$")

USAGE = """\
usage: python -m spinup_lite.run ALGO --env ENV_ID [--kwarg value ...]
       python -m spinup_lite.run --resume RUN_DIR [--epochs N]
       python -m spinup_lite.run test_policy RUN_DIR [options]
       python -m spinup_lite.run plot DIR [DIR ...] [options]

algorithms:  {algos}   (--cpu N works with {parallel})
subcommands: test_policy (watch or record a trained agent), plot (learning curves)

Every keyword argument of the algorithm is a flag; several values run one experiment per combination:
  python -m spinup_lite.run ppo --env CartPole-v1 --exp_name cartpole --seed 0 10 --clip_ratio 0.1 0.2
Special flags: --env/--env_name, --hid (= --ac_kwargs:hidden_sizes), --act (= --ac_kwargs:activation,
e.g. torch.nn.ReLU), --cpu/--num_cpu N|auto, --exp_name, --data_dir, --datestamp/--dt.
--incremental continues a grid (or one run) that was stopped: the same command line with --incremental
skips the runs that are done, resumes the interrupted ones and starts the others.
A shorthand for folder names goes in brackets: --hid[h] [32,32] [64,32].
`python -m spinup_lite.run ALGO --help` shows every argument of ALGO; `test_policy --help`, `plot --help` too.
"""


# ----------------------------------------------------------------------------------------------------------
# Parsing the flags
# ----------------------------------------------------------------------------------------------------------

class Flag:
    """One flag of the command line: ``--hid[h] [32,32] [64,32]`` -> key, shorthand and raw values."""

    def __init__(self, text, key, shorthand, values):
        self.text = text            # the flag as typed, e.g. '--hid[h]', for error messages
        self.key = key              # the key it stands for, e.g. 'ac_kwargs:hidden_sizes'
        self.shorthand = shorthand  # None when no brackets were given
        self.values = values        # list of str, as typed

    def __repr__(self):
        return "Flag(%r, %r, %r, %r)" % (self.text, self.key, self.shorthand, self.values)


def parse_flags(tokens):
    """Split the words after the algorithm into flags, in the order given (no algorithm knowledge here).

    ``--name=value`` is read as ``--name value``. Aliases (``--env``, ``--hid``, ``--act``, ``--cpu``,
    ``--dt``) are turned into the keys they stand for.

    Returns:
        dict key -> :class:`Flag`, in command-line order.
    """
    flags = {}
    current = None
    for token in tokens:
        if not token.startswith("--"):
            if current is None:
                raise UserError("%r is not after a flag; flags start with two dashes, e.g. --epochs 10" % token)
            current.values.append(token)
            continue
        text, equals, value = token.partition("=")
        match = _FLAG_PATTERN.match(text)
        if match is None:
            raise UserError("%r is not a valid flag; write --name value, --name[shorthand] value or "
                            "--name:key value" % token)
        name = match.group("name")
        key = FLAG_ALIASES.get(name, name)
        if key in flags:
            raise UserError("%s is given twice (as %s and %s); give all its values after one flag"
                            % (key, flags[key].text, text))
        current = Flag(text, key, match.group("shorthand"), [value] if equals else [])
        flags[key] = current
    return flags


def _suggest(word, choices, prefix=""):
    """`` (did you mean X?)`` for the closest choice (written with ``prefix``), or an empty string."""
    choices = list(choices)
    # A choice that starts with (or contains) the word is what a user who abbreviated meant: --clip means
    # --clip_ratio, even though difflib finds --cpu closer.
    starting = sorted((c for c in choices if c.startswith(word)), key=len)
    containing = sorted((c for c in choices if word in c), key=len)
    close = starting or containing or difflib.get_close_matches(word, choices, n=1, cutoff=0.5)
    return " (did you mean %s%s?)" % (prefix, close[0]) if close else ""


# ----------------------------------------------------------------------------------------------------------
# Algorithms and environments
# ----------------------------------------------------------------------------------------------------------

def check_algorithm_name(name):
    """Raise a UserError (with the closest name) unless ``name`` is one of spinup_lite's algorithms."""
    if name not in ALGORITHMS:
        raise UserError("unknown algorithm %r%s; choose one of %s, or the subcommands %s"
                        % (name, _suggest(name, ALGORITHMS + tuple(SUBCOMMANDS)), ", ".join(ALGORITHMS),
                           " and ".join(SUBCOMMANDS)))


def load_algorithm(name):
    """The training function ``spinup_lite.<name>``, imported only now (importing torch takes a while)."""
    check_algorithm_name(name)
    return getattr(spinup_lite, name)


def algorithm_parameters(name):
    """``{name: inspect.Parameter}`` of algorithm ``name``, without importing it unless it is imported already.

    The flags are checked against these before torch is imported, so that a mistake is answered at once.
    The defaults that are code (``actor_critic=core.MLPActorCritic``) are stand-ins
    (:class:`~spinup_lite.utils.static_signature.CodeDefault`); names, order and literal defaults are the
    function's own (tests/utils/test_static_signature.py compares them with ``inspect.signature``).
    """
    check_algorithm_name(name)
    loaded = vars(spinup_lite).get(name)
    if loaded is not None:
        return dict(inspect.signature(loaded).parameters)
    path = osp.join(osp.dirname(osp.abspath(spinup_lite.__file__)), "algos", name, name + ".py")
    return read_parameters(path, name)


def check_env_id(env_id):
    """Make sure ``env_id`` names a registered Gymnasium environment whose code can be imported.

    Raises:
        UserError: unknown id (with the closest registered ids) or a missing optional dependency.
    """
    import gymnasium as gym
    from gymnasium.envs.registration import load_env_creator

    extras = ("MuJoCo and Box2D environments need their extras: pip install \"gymnasium[mujoco]\" "
              "\"gymnasium[box2d]\"")
    if not isinstance(env_id, str):
        raise UserError("--env needs a Gymnasium environment id such as CartPole-v1, got %r" % (env_id,))
    try:
        spec = gym.spec(env_id)
    except gym.error.Error:
        registered = list(gym.envs.registry)
        close = difflib.get_close_matches(env_id, registered, n=3, cutoff=0.6)
        close += [known for known in registered if known.lower() == env_id.lower() and known not in close]
        hint = ("did you mean %s? " % " or ".join(close)) if close else ""
        raise UserError("unknown environment %r; %s(python -c \"import gymnasium; gymnasium.pprint_registry()\" "
                        "lists them; %s)" % (env_id, hint, extras))
    if isinstance(spec.entry_point, str):
        try:
            load_env_creator(spec.entry_point)  # imports the module: finds a missing box2d/mujoco now
        except (gym.error.Error, ImportError) as err:
            raise UserError("the environment %s cannot be loaded (%s); %s"
                            % (env_id, " ".join(str(err).split()), extras))


# ----------------------------------------------------------------------------------------------------------
# Checking values against the algorithm's signature
# ----------------------------------------------------------------------------------------------------------

def _type_name(value):
    return type(value).__name__


def check_value(flag, value, parameters, named_values=()):
    """Raise a UserError if ``value`` cannot be right for ``flag``; return the value (maybe tidied).

    The check uses the type of the algorithm's default where that is a bool, int, float, str or dict, and
    knows what hidden sizes and activations look like. ``named_values`` are words accepted as they are.
    """
    key = flag.key
    if isinstance(value, str) and value in named_values:
        return value
    if key == "ac_kwargs:hidden_sizes":
        if isinstance(value, int) and not isinstance(value, bool):
            value = [value]
        if not (isinstance(value, (list, tuple)) and value and
                all(isinstance(size, int) and not isinstance(size, bool) and size > 0 for size in value)):
            raise UserError("%s needs lists of layer sizes such as [64,64] (no spaces, or quote it), got %r"
                            % (flag.text, value))
        return value
    if key == "ac_kwargs:activation":
        if not isinstance(value, type):
            from spinup_lite.utils.safe_eval import _suggest_activation
            guess = _suggest_activation(str(value))
            raise UserError("%s needs a torch.nn activation class such as torch.nn.%s, got %r"
                            % (flag.text, guess or "ReLU", value))
        return value
    if ":" in key or key not in parameters:
        return value
    if value is None and key in NONE_ALLOWED:
        return value  # e.g. --max_grad_norm None: no gradient clipping
    default = parameters[key].default
    if default is inspect.Parameter.empty or default is None:
        return value
    expected = None
    if isinstance(default, bool):
        ok, expected = isinstance(value, bool), "True or False"
    elif isinstance(default, int):
        if isinstance(value, float) and value.is_integer():
            value = int(value)  # --replay_size 1e6 means the whole number 1000000
        ok, expected = isinstance(value, int) and not isinstance(value, bool), "a whole number"
    elif isinstance(default, float):
        ok, expected = isinstance(value, (int, float)) and not isinstance(value, bool), "a number"
    elif isinstance(default, str):
        ok, expected = isinstance(value, str), "a string"
    elif isinstance(default, dict):
        ok, expected = isinstance(value, dict), "a dict such as \"dict(a=1)\" (or use %s:KEY VALUE)" % flag.text
    elif callable(default):
        ok = not isinstance(value, str)
        if not ok:
            raise UserError("%s expects a Python class or function, which can only be given from a script, "
                            "got the text %r" % (flag.text, value))
    else:
        ok = True
    if not ok:
        raise UserError("%s expects %s%s (its default is %r), got %r (%s)"
                        % (flag.text, expected, "".join(" or %r" % word for word in named_values), default,
                           value, _type_name(value)))
    return value


def _single_value(flag, kind):
    """The one value of a configuration flag (raw text)."""
    if len(flag.values) != 1:
        raise UserError("%s takes exactly one value (%s), got %d" % (flag.text, kind, len(flag.values)))
    return flag.values[0]


def _parse_num_cpu(flag, algo):
    text = _single_value(flag, "a number of processes or auto")
    value = safe_eval(text)
    if value != "auto" and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
        raise UserError("%s needs a number of processes (1 or more) or auto, got %r" % (flag.text, text))
    if algo not in PARALLEL_ALGORITHMS and value != 1:
        raise UserError("%s runs in a single process, so %s %s cannot be used with it; only %s can use several "
                        "processes" % (algo, flag.text, text, ", ".join(PARALLEL_ALGORITHMS)))
    return value


def _parse_switch(flag):
    if not flag.values:
        return True
    value = safe_eval(_single_value(flag, "True or False, or nothing"))
    if not isinstance(value, bool):
        raise UserError("%s is a switch: give it alone, or with True or False, got %r" % (flag.text, value))
    return value


# ----------------------------------------------------------------------------------------------------------
# Commands
# ----------------------------------------------------------------------------------------------------------

def print_algorithm_help(algo):
    """Print the signature and docstring of an algorithm, and the launcher's own flags."""
    fn = load_algorithm(algo)
    print("%s%s\n" % (algo, inspect.signature(fn)))
    print(inspect.getdoc(fn) or "(no docstring)")
    print("\nLauncher flags (besides the arguments above): --env ENV_ID, --hid [64,64], --act torch.nn.Tanh, "
          "--cpu N|auto%s, --exp_name NAME (default cmd_%s), --data_dir DIR, --datestamp, --incremental."
          % ("" if algo in PARALLEL_ALGORITHMS else " (1 only for " + algo + ")", algo))


def build_grid(algo, tokens):
    """Read the flags of ``ALGO ...`` and return ``(grid, fn, run_kwargs)`` ready for ``grid.run``.

    Everything is checked here, before anything is launched; the flags even before the algorithm (and torch)
    is imported, the environments before torch too.
    """
    parameters = algorithm_parameters(algo)
    flags = parse_flags(tokens)

    config = dict(num_cpu=1, exp_name="cmd_" + algo, data_dir=None, datestamp=False, incremental=False)
    for key in CONFIG_FLAGS:
        flag = flags.pop(key, None)
        if flag is None:
            continue
        if key == "num_cpu":
            config[key] = _parse_num_cpu(flag, algo)
        elif key in ("datestamp", "incremental"):
            config[key] = _parse_switch(flag)
        else:
            config[key] = _single_value(flag, "a name" if key == "exp_name" else "a folder")
    if "resume" in flags:
        raise UserError("--resume continues an existing run and takes no other flags but --epochs: "
                        "python -m spinup_lite.run --resume RUN_DIR [--epochs N]")

    valid = sorted(set(parameters) - set(LAUNCHER_FILLED)) + ["env", "hid", "act", "cpu", "exp_name",
                                                                 "data_dir", "datestamp", "incremental"]
    grid = ExperimentGrid(name=config["exp_name"])
    for key, flag in flags.items():
        top = key.split(":")[0]
        if top in LAUNCHER_FILLED:
            raise UserError("%s cannot be set from the command line: %s" % (flag.text, LAUNCHER_FILLED[top]))
        if key != "env_name" and top not in parameters:
            raise UserError("%s is not an argument of %s%s; `python -m spinup_lite.run %s --help` lists them"
                            % (flag.text, algo, _suggest(top, valid, prefix="--"), algo))
        if ":" in key and not isinstance(parameters[top].default, dict):
            raise UserError("%s sets an entry of %s, but %s is not a dict argument of %s"
                            % (flag.text, top, top, algo))
        if not flag.values:
            raise UserError("%s was given no value; write it as %s VALUE [VALUE ...]" % (flag.text, flag.text))
        named = NAMED_VALUES.get(algo, {}).get(key, ())
        values = [check_value(flag, safe_eval(text), parameters, named) for text in flag.values]
        grid.add(key, values, shorthand=flag.shorthand)
    for env_id in grid.vals[grid.keys.index("env_name")] if "env_name" in grid.keys else ():
        check_env_id(env_id)   # after the other flags: it imports gymnasium
    if "env_name" not in grid.keys:
        raise UserError("say which environment to train on with --env ENV_ID, e.g. --env CartPole-v1")
    fn = load_algorithm(algo)
    run_kwargs = dict(num_cpu=config["num_cpu"], data_dir=config["data_dir"], datestamp=config["datestamp"],
                      incremental=config["incremental"])
    return grid, fn, run_kwargs


def resume(tokens, algo=None):
    """``--resume RUN_DIR [--epochs N]``: run the launch recorded in RUN_DIR/launch.json again, resuming."""
    flags = parse_flags(tokens)
    run_dir = _single_value(flags.pop("resume"), "the folder of the run")
    epochs_flag = flags.pop("epochs", None)
    if flags:
        raise UserError("only --epochs can be changed when resuming a run, not %s"
                        % ", ".join(flag.text for flag in flags.values()))
    if not osp.isdir(run_dir):
        raise UserError("cannot resume %s: there is no such folder" % run_dir)
    check_not_locked(run_dir)  # a run still going is the first thing to know about
    launch = read_launch_file(run_dir)
    checkpoint = osp.join(run_dir, "pyt_save", "checkpoint.pt")
    has_checkpoint = osp.isfile(checkpoint)
    if has_checkpoint:
        from spinup_lite.utils.logx import DAMAGED_CHECKPOINT_ADVICE, check_torch_file

        check_torch_file(checkpoint, DAMAGED_CHECKPOINT_ADVICE)
    if launch.get("not_saved"):
        raise UserError("cannot resume %s from the command line: launch.json could not record %s; call the "
                        "training function again with logger_kwargs=dict(output_dir=..., resume=True)"
                        % (run_dir, ", ".join(sorted(launch["not_saved"]))))
    recorded = launch.get("algo")
    if recorded not in ALGORITHMS:
        raise UserError("cannot resume %s: it was launched with %s, not with one of spinup_lite's algorithms"
                        % (run_dir, launch.get("thunk")))
    if algo is not None and algo != recorded:
        raise UserError("%s was trained with %s, not %s; resume it with python -m spinup_lite.run --resume %s"
                        % (run_dir, recorded, algo, run_dir))
    fn = load_algorithm(recorded)
    kwargs = dict(launch["kwargs"])
    if epochs_flag is not None:
        epochs = safe_eval(_single_value(epochs_flag, "the new total number of epochs"))
        if isinstance(epochs, float) and epochs.is_integer():
            epochs = int(epochs)
        if isinstance(epochs, bool) or not isinstance(epochs, int) or epochs < 1:
            raise UserError("--epochs needs a whole number of epochs (the new total), got %r" % (epochs,))
        kwargs["epochs"] = epochs
    if launch.get("env_name") is not None:
        kwargs["env_name"] = launch["env_name"]
    logger_kwargs = dict(output_dir=run_dir, exp_name=launch["exp_name"], resume=has_checkpoint)
    if not has_checkpoint:
        print("Note: %s has no pyt_save/checkpoint.pt (it stopped before its first epoch ended), so it starts "
              "again from the beginning, with the arguments of its launch.json" % run_dir, flush=True)
    call_experiment(launch["exp_name"], fn, seed=launch["seed"], num_cpu=launch["num_cpu"],
                    logger_kwargs=logger_kwargs, **kwargs)


def run_subcommand(name, argv):
    """Hand ``argv`` to ``spinup_lite.utils.<name>.main`` (imported only now)."""
    module_name = SUBCOMMANDS[name]
    if importlib.util.find_spec(module_name) is None:
        raise UserError("the %s command is not part of this installation yet (no module %s)" % (name, module_name))
    result = importlib.import_module(module_name).main(argv)
    return result if isinstance(result, int) else 0


def _dispatch(argv):
    bugs.from_environment()   # a misspelt SPINUP_LITE_BUGS stops here, before any run starts
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(USAGE.format(algos=", ".join(ALGORITHMS), parallel=", ".join(PARALLEL_ALGORITHMS)), end="")
        return 0
    command, rest = argv[0], argv[1:]
    if command == "--resume" or command.startswith("--resume="):
        return resume(argv) or 0
    if command in SUBCOMMANDS:
        return run_subcommand(command, rest)
    if command.startswith("-"):
        raise UserError("the first word must be an algorithm (%s), a subcommand (%s) or --resume, got %s"
                        % (", ".join(ALGORITHMS), ", ".join(SUBCOMMANDS), command))
    algo = command
    check_algorithm_name(algo)  # unknown names fail here, before the flags are looked at
    if any(token in ("-h", "--help") for token in rest):
        print_algorithm_help(algo)
        return 0
    if any(token == "--resume" or token.startswith("--resume=") for token in rest):
        return resume(rest, algo=algo) or 0
    grid, fn, run_kwargs = build_grid(algo, rest)
    try:
        grid.run(fn, **run_kwargs)
    except KeyboardInterrupt as interrupt:
        if run_kwargs["incremental"] or len(grid.variants()) > 1:
            interrupt.grid_argv = argv   # the line after it tells how to continue the whole grid
        raise
    return 0


def _what_was_kept(run_dir):
    """How far the run in ``run_dir`` got, for the line after Ctrl-C or a write that failed."""
    _, epochs, _ = run_state(run_dir, None)
    if not osp.isdir(run_dir):
        return "nothing was saved"
    if osp.isfile(osp.join(run_dir, "pyt_save", "checkpoint.pt")):
        return "%d whole epoch(s) in progress.txt and the last checkpoint are kept" % epochs
    return "no checkpoint was saved yet, so it starts again from the beginning"


def interruption_line(interrupt, argv):
    """The one line after Ctrl-C: which run stopped, what it kept, and the command that continues it."""
    run_dir = getattr(interrupt, "output_dir", None)
    grid_argv = getattr(interrupt, "grid_argv", None)
    if grid_argv is not None:
        command = ["python", "-m", "spinup_lite.run"] + list(grid_argv)
        if not any(word == "--incremental" or word.startswith("--incremental=") for word in grid_argv):
            command.append("--incremental")
        where = ("the grid stopped in the run %s (%s)" % (run_dir, _what_was_kept(run_dir)) if run_dir
                 else "the grid stopped between two runs")
        return "%s; continue it with: %s (finished runs are skipped)" % (where, shlex.join(command))
    if run_dir is None:
        return "stopped before a run started; nothing was saved"
    return ("the run %s stopped (%s); continue it with: python -m spinup_lite.run --resume %s"
            % (run_dir, _what_was_kept(run_dir), shlex.quote(run_dir)))


def main(argv=None):
    """The ``spinup-lite`` command. Returns the exit code: 0, 2 for a usage error, 130 after Ctrl-C, or a failed
    run's code."""
    from_command_line = argv is None   # then the process ends here after a Ctrl-C (exit_after_answer)
    argv = sys.argv[1:] if argv is None else list(argv)
    # The first Ctrl-C stops the run, a second one cannot cut this short.
    with interrupts.raise_once_on_sigint():
        try:
            interrupts.release_held_sigint()   # a Ctrl-C held back while this module loaded is raised here
            return _dispatch(argv)
        except UserError as err:
            print("spinup_lite: error: %s" % " ".join(str(err).split()), file=sys.stderr)
            return 2
        except ExperimentFailed as failure:
            return failure.code  # the message was printed when it happened
        except KeyboardInterrupt as interrupt:
            print("spinup_lite: interrupted: %s" % interruption_line(interrupt, argv), file=sys.stderr, flush=True)
            if from_command_line:
                interrupts.exit_after_answer(interrupts.INTERRUPTED_EXIT)
            return interrupts.INTERRUPTED_EXIT


if __name__ == "__main__":
    sys.exit(main())
