"""Running one experiment: :func:`call_experiment` runs a training function in a fresh Python subprocess.

The call is checked before anything is created; the run folder is locked against a second writer while the
subprocess runs, ``launch.json`` is written so that the run can be resumed, and the subprocess dies with its
launcher. Part of :mod:`spinup_lite.utils.run_utils`, which gathers the launcher's public names.
"""
import base64
import json
import os
import os.path as osp
import shlex
import signal
import subprocess
import sys
import zlib

from spinup_lite.utils import checks, interrupts, run_lock, write_errors
from spinup_lite.utils.errors import UserError
from spinup_lite.utils.run_folder import LAUNCH_FILE, check_output_dir, setup_logger_kwargs, write_launch_file

_RULE = "=" * 80
# The exit status of a training subprocess after a UserError (run_entrypoint prints it as one line).
USER_ERROR_EXIT = 2


class ExperimentFailed(SystemExit):
    """The subprocess of an experiment exited with an error.

    It is a ``SystemExit``: left uncaught, a script stops with the subprocess's exit code and no extra
    traceback (the subprocess already printed its own). Catch it to carry on after a failed run.

    Attributes:
        exp_name (str), output_dir (str), returncode (int): what failed, where, and its exit code.
    """

    def __init__(self, exp_name, output_dir, returncode):
        super().__init__(returncode if returncode > 0 else 1)
        self.exp_name = exp_name
        self.output_dir = output_dir
        self.returncode = returncode

    def __str__(self):
        how = ("was stopped by signal %d" % -self.returncode if self.returncode < 0
               else "exited with code %d" % self.returncode)
        return ("experiment %s failed: its process %s (its own messages are above); what it saved so far is "
                "in %s" % (self.exp_name, how, self.output_dir))


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C (SIGINT) stopped an experiment; its subprocess has ended, and what it saved is kept.

    It is a ``KeyboardInterrupt``, so a script's ``except KeyboardInterrupt`` still catches it.

    Attributes:
        exp_name (str), output_dir (str): which run stopped, and the folder to resume it from.
    """

    def __init__(self, exp_name, output_dir):
        super().__init__(output_dir)
        self.exp_name = exp_name
        self.output_dir = output_dir


def resolve_num_cpu(num_cpu):
    """``'auto'`` -> ``os.cpu_count()``; an int >= 1 is returned as is; anything else is a UserError."""
    if num_cpu == "auto":
        return os.cpu_count() or 1
    if isinstance(num_cpu, bool) or not isinstance(num_cpu, int) or num_cpu < 1:
        raise UserError("num_cpu must be a whole number of processes (1 or more) or 'auto', got %r" % (num_cpu,))
    return num_cpu


def _banner(lines, color):
    """Print ``lines`` between two rules, in colour when stdout is a terminal."""
    text = "\n".join([_RULE] + lines + [_RULE])
    if sys.stdout.isatty():
        from spinup_lite.utils.logx import colorize
        text = colorize(text, color, bold=True)
    print(text, flush=True)


def _encode_thunk(fn):
    """cloudpickle ``fn`` and make it a single command-line-safe word (zlib + urlsafe base64)."""
    import cloudpickle

    return base64.urlsafe_b64encode(zlib.compress(cloudpickle.dumps(fn))).decode("ascii")


def _subprocess_env():
    """os.environ plus a PYTHONPATH that lets the subprocess import spinup_lite and the caller's modules."""
    package_root = osp.dirname(osp.dirname(osp.dirname(osp.abspath(__file__))))
    paths = [package_root, os.getcwd()] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    return dict(os.environ, PYTHONPATH=os.pathsep.join(dict.fromkeys(paths)))


def call_experiment(exp_name, thunk, seed=0, num_cpu=1, data_dir=None, datestamp=False, **kwargs):
    """Run ``thunk(seed=seed, logger_kwargs=..., **kwargs)`` in a fresh Python subprocess.

    First the call is checked without creating anything: the arguments of spinup_lite's algorithms and the
    environment's spaces (:func:`spinup_lite.utils.checks.check_training_call`) and the output folder
    (:func:`check_output_dir`). Then the output folder is locked (``run.lock``, see
    :mod:`spinup_lite.utils.run_lock`) for as long as the subprocess runs, a banner shows the name, the
    output folder and the kwargs, and ``launch.json`` is written into the output folder. After the run, a
    second banner says how to watch and plot the result. The subprocess dies with this process: killing the
    launcher stops the training.

    ``env_name`` is special: if it is one of the kwargs, the thunk gets ``env_fn`` instead, a function that
    calls ``gymnasium.make(env_name)`` (inside the subprocess). ``logger_kwargs``, when not given, comes from
    :func:`setup_logger_kwargs`; give it yourself to choose the folder (``--resume`` does this).

    The thunk is serialized with cloudpickle and run by ``python -m spinup_lite.utils.run_entrypoint``,
    which starts ``num_cpu`` processes linked by torch.distributed when ``num_cpu > 1``.

    Args:
        exp_name (str): name of the experiment (used for the output folder).
        thunk (callable): the training function, e.g. ``spinup_lite.ppo``.
        seed (int): seed for the random number generators, passed on to the thunk.
        num_cpu (int or 'auto'): number of processes; 'auto' uses every CPU.
        data_dir (str): folder for the results; None means ``DEFAULT_DATA_DIR`` from user_config.py.
        datestamp (bool): put the date and time into the folder names.
        **kwargs: passed on to the thunk.

    Returns:
        str: the output folder of the run.

    Raises:
        UserError: the call cannot work (bad arguments, spaces or output folder), or another process is
            writing into the output folder; nothing was created or started.
        ExperimentFailed: the subprocess exited with an error (after printing its own message).
    """
    num_cpu = resolve_num_cpu(num_cpu)
    kwargs["seed"] = seed
    if "logger_kwargs" not in kwargs:
        kwargs["logger_kwargs"] = setup_logger_kwargs(exp_name, seed, data_dir, datestamp)
    output_dir = kwargs["logger_kwargs"]["output_dir"]
    checks.check_training_call(thunk, {key: value for key, value in kwargs.items() if key != "logger_kwargs"},
                               num_cpu)
    check_output_dir(output_dir)

    lock = run_lock.lock_run_dir(output_dir)
    try:
        _run_in_subprocess(exp_name, thunk, num_cpu, output_dir, kwargs)
    finally:
        if lock is not None:
            lock.release()

    folder = shlex.quote(output_dir)
    _banner(["Finished experiment %s; its results are in %s" % (exp_name, output_dir),
             "",
             "Watch the trained agent:  python -m spinup_lite.run test_policy %s" % folder,
             "Plot the learning curve:  python -m spinup_lite.run plot %s" % folder,
             "Train it for longer:      python -m spinup_lite.run --resume %s --epochs N" % folder],
            color="green")
    return output_dir


def _run_in_subprocess(exp_name, thunk, num_cpu, output_dir, kwargs):
    """The part of :func:`call_experiment` that runs while the lock of ``output_dir`` is held."""
    from spinup_lite.utils.logx import convert_json
    from spinup_lite.utils.run_entrypoint import PARENT_PID_ENV

    seed = kwargs["seed"]
    shown = {key: value for key, value in kwargs.items() if key != "logger_kwargs"}
    _banner(["Running experiment: %s" % exp_name,
             "Results go to:      %s" % output_dir,
             "Processes:          %d" % num_cpu,
             "with these arguments:",
             json.dumps(convert_json(shown), indent=4, sort_keys=True)], color="cyan")
    with write_errors.writing(osp.join(output_dir, LAUNCH_FILE), "nothing was started", "run it again {when}"):
        write_launch_file(output_dir, exp_name, thunk, seed, num_cpu,
                          {key: value for key, value in kwargs.items() if key != "seed"})

    def thunk_with_env():
        # Runs inside the subprocess: only there is the environment made.
        if "env_name" in kwargs:
            import gymnasium

            env_name = kwargs.pop("env_name")
            kwargs["env_fn"] = lambda: gymnasium.make(env_name)
        thunk(**kwargs)

    command = [sys.executable, "-m", "spinup_lite.utils.run_entrypoint", "--num_cpu", str(num_cpu),
               _encode_thunk(thunk_with_env)]
    # The subprocess must not outlive this process (PARENT_PID_ENV), and this process holds the folder's
    # lock for it (HELD_BY_LAUNCHER_ENV), so its logger does not try to take the lock a second time.
    env = dict(_subprocess_env(), **{PARENT_PID_ENV: str(os.getpid()),
                                     run_lock.HELD_BY_LAUNCHER_ENV: osp.realpath(output_dir)})
    process = None
    try:
        with interrupts.sigint_blocked():   # a Ctrl-C now waits until the subprocess has set up its handler
            process = subprocess.Popen(command, env=env)
        returncode = process.wait()
    except KeyboardInterrupt:
        if process is not None:
            _stop(process)
        raise RunInterrupted(exp_name, output_dir)
    if returncode in (interrupts.INTERRUPTED_EXIT, -signal.SIGINT):   # SIGINT reached the subprocess alone
        raise RunInterrupted(exp_name, output_dir)
    if returncode != 0:
        failure = ExperimentFailed(exp_name, output_dir, returncode)
        if returncode != USER_ERROR_EXIT:   # after a UserError the subprocess has said what is wrong, in one line
            print("spinup_lite: error: %s" % failure, file=sys.stderr, flush=True)
        raise failure


def _stop(process, grace=10.0):
    """End a subprocess after Ctrl-C: SIGINT (in case only this process got it), then SIGKILL after ``grace``
    seconds. Its handler exits at once, so the grace only matters if it hangs inside a long C call."""
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
