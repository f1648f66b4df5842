"""Where the runs of a grid are started: in this process one by one, by the worker processes of a local
pool, or as Ray tasks. Each run is one :func:`~spinup_lite.utils.experiment.call_experiment`.
Part of :mod:`spinup_lite.utils.run_utils`; :func:`spinup_lite.utils.grid_runner.run_grids` chooses the backend.
"""
import contextlib
import os
import os.path as osp
import sys
import time

from spinup_lite.utils import interrupts, run_lock
from spinup_lite.utils.errors import UserError
from spinup_lite.utils.experiment import ExperimentFailed, call_experiment
from spinup_lite.utils.grid_runs import RUN_DONE, RUN_PARTIAL, RUN_RUNNING

BACKENDS = ("local", "ray")
# What a run printed, when it ran in a worker process or a Ray task (appended to on every launch).
RUN_LOG_FILE = "stdout.txt"


def _launch(run, options):
    """Start, continue or skip one run, in this process; returns the outcome word.

    In an incremental grid, what to do is decided right before the run would start, not when the grid
    started (another command may have trained it since), and under the run's lock: two commands that share
    a data directory can never both decide to train the same run. A run whose lock another process holds is
    left to it.

    Raises what :func:`call_experiment` raises.
    """
    if not options["incremental"]:
        return _start(run, options, resume=False)
    try:
        lock = run_lock.lock_run_dir(run.output_dir)
    except UserError:
        if run.refresh() == RUN_RUNNING:
            return RUN_RUNNING
        raise
    try:
        state = run.refresh()   # under the lock: no other process can start or finish it meanwhile
        if state == RUN_DONE:
            return state
        return _start(run, options, resume=state == RUN_PARTIAL)
    finally:
        if lock is not None:
            lock.release()


def _start(run, options, resume):
    """One :func:`call_experiment` of ``run``, from its checkpoint when ``resume``; returns the outcome word."""
    kwargs = dict(run.kwargs)
    if resume:
        # The resume of `python -m spinup_lite.run --resume`: the same folder, with resume=True.
        kwargs["logger_kwargs"] = dict(output_dir=run.output_dir, exp_name=run.name, resume=True)
    elif options["fixed_folders"]:
        kwargs["logger_kwargs"] = dict(output_dir=run.output_dir, exp_name=run.name)
    call_experiment(run.name, run.function, num_cpu=options["num_cpu"], data_dir=options["data_dir"],
                    datestamp=options["datestamp"], **kwargs)
    return "resumed" if resume else "finished"


def _run_one_by_one(runs, todo, options, progress):
    for position, index in enumerate(todo):
        start = time.time()
        try:
            outcome = _launch(runs[index], options)
        except ExperimentFailed:
            left = len(todo) - position - 1
            if left:
                print("spinup_lite: the %d run(s) after it in the grid were not started" % left,
                      file=sys.stderr, flush=True)
            raise
        if options["incremental"] or len(todo) > 1:
            progress.report(index, outcome, seconds=time.time() - start)


@contextlib.contextmanager
def _output_to(path):
    """Send everything this process and its children write to stdout and stderr to the file ``path``."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    with open(path, "ab") as log:
        os.dup2(log.fileno(), 1)
        os.dup2(log.fileno(), 2)
    try:
        yield
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        os.close(saved[0])
        os.close(saved[1])


@contextlib.contextmanager
def _one_torch_thread():
    """Training processes started meanwhile use one thread each: several runs share the machine's cores."""
    before = os.environ.get("OMP_NUM_THREADS")
    os.environ["OMP_NUM_THREADS"] = "1"
    try:
        yield
    finally:
        if before is None:
            os.environ.pop("OMP_NUM_THREADS", None)
        else:
            os.environ["OMP_NUM_THREADS"] = before


def _launch_in_worker(payload):
    """What a pool worker or a Ray task runs: one run, its output in its folder's stdout.txt.

    Args:
        payload (bytes): cloudpickled ``(index, GridRun, options)``.

    Returns:
        ``(index, outcome, message, seconds, returncode)``; it never raises, so one broken run does not take
        the pool down.
    """
    import cloudpickle

    index, run, options = cloudpickle.loads(payload)
    start = time.time()
    if options["incremental"] and run.refresh() in (RUN_DONE, RUN_RUNNING):
        return index, run.state, None, None, 0
    try:
        os.makedirs(run.output_dir, exist_ok=True)
        with _one_torch_thread(), _output_to(osp.join(run.output_dir, RUN_LOG_FILE)):
            outcome = _launch(run, options)
        return index, outcome, None, time.time() - start, 0
    except ExperimentFailed as failure:
        return index, "failed", str(failure), time.time() - start, failure.code
    except KeyboardInterrupt:   # its training was stopped by Ctrl-C; the grid's own process says what next
        return index, "failed", "interrupted", time.time() - start, interrupts.INTERRUPTED_EXIT
    except UserError as err:
        if run.refresh() == RUN_RUNNING:   # another process took its lock since we looked
            return index, "running", None, None, 0
        return index, "failed", " ".join(str(err).split()), None, 2


def _pool_worker_init(parent_pid):
    """A pool worker dies with the process that made the pool, even when that one is killed with SIGKILL."""
    from spinup_lite.utils import run_entrypoint

    os.environ[run_entrypoint.PARENT_PID_ENV] = str(parent_pid)
    run_entrypoint.die_with_parent()
    interrupts.ignore_sigint()   # Ctrl-C: the training stops by itself, the pool's owner decides the rest


def _run_in_pool(runs, todo, options, num_workers, progress):
    import concurrent.futures
    import multiprocessing

    import cloudpickle

    # spawn: a fresh interpreter per worker, rather than a fork of this one (which has torch and an
    # environment loaded, and maybe threads).
    pool = concurrent.futures.ProcessPoolExecutor(num_workers, mp_context=multiprocessing.get_context("spawn"),
                                                  initializer=_pool_worker_init, initargs=(os.getpid(),))
    try:
        # The workers start during submit(): with SIGINT held back, so that a Ctrl-C in their start-up waits
        # for _pool_worker_init, which ignores it.
        with interrupts.sigint_blocked():
            futures = {pool.submit(_launch_in_worker, cloudpickle.dumps((index, runs[index], options))): index
                       for index in todo}
        for future in concurrent.futures.as_completed(futures):
            try:
                index, outcome, message, seconds, returncode = future.result()
            except Exception as err:   # the worker process itself died
                index, outcome, message, seconds, returncode = futures[future], "failed", repr(err), None, 1
            progress.report(index, outcome, message, seconds, returncode)
    except BaseException:
        # Ctrl-C, or this process failing: the runs in progress stop too (their training processes die with
        # their worker, and what they saved is kept). Otherwise the interpreter's exit would wait for them.
        workers = list((pool._processes or {}).values())   # private, but the pool's only handle on them
        pool.shutdown(wait=False, cancel_futures=True)
        for worker in workers:
            worker.kill()
        raise
    pool.shutdown()


def _connect_ray(address):
    """Import ray (an optional extra) and join the cluster at ``address``, or start a local instance.

    Nothing is done when ``ray.init`` was called already (a test's ``ray.init(num_cpus=2)``, say).

    Returns:
        ``(ray, started_here)``: the module, and whether this call connected (so must disconnect).
    """
    try:
        import ray
    except ImportError:
        raise UserError("the Ray backend needs the ray package: pip install \"spinup_lite[ray]\" (or pip install "
                        "ray), or use the local backend with --workers N")
    if ray.is_initialized():
        return ray, False
    try:
        if address is None:
            ray.init(include_dashboard=False)
        else:
            ray.init(address=address)
    except (ConnectionError, ValueError, RuntimeError) as err:
        raise UserError("cannot join the Ray cluster at %s (%s); start it with `ray start --head`, or leave the "
                        "address out to start Ray on this machine only"
                        % (address, " ".join(str(err).split())[:200]))
    return ray, True


def _run_on_ray(ray, runs, todo, options, progress):
    import cloudpickle

    task = ray.remote(_launch_in_worker)
    refs = {}
    for index in todo:
        payload = cloudpickle.dumps((index, runs[index], options))
        ref = task.options(num_cpus=options["num_cpu"], name="spinup_lite " + runs[index].label).remote(payload)
        refs[ref] = index
    pending = list(refs)
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        for ref in ready:
            try:
                index, outcome, message, seconds, returncode = ray.get(ref)
            except Exception as err:   # the task's worker died, or Ray gave up on it
                text = " ".join(str(err).split())[:300]
                index, outcome, message, seconds, returncode = refs[ref], "failed", text, None, 1
            progress.report(index, outcome, message, seconds, returncode)
