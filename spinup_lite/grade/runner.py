"""The sandboxed side of the grader, started by :mod:`spinup_lite.grade.sandbox` through
:data:`spinup_lite.grade.isolation.BOOTSTRAP` as ``python -I ... JOB_DIR INDICES``.

This module runs in a **separate process**, inside the sandbox when there is one
(:mod:`spinup_lite.grade.isolation`). It

1. caps its own address space (``RLIMIT_AS``) before importing torch,
2. installs an audit hook (:class:`WriteGuard`) that refuses writes outside the job folder, looking into other
   processes under ``/proc`` and changes of resource limits,
3. loads the submission (the copy of the student's file in the job folder, imported as a module, or a
   cloudpickled namespace from a notebook),
4. waits for the checks' inputs: the grader writes them into the job's ``cases`` folder only after this
   process has started (making them needs torch too, so the grader imports it meanwhile, on the other core),
   and then creates ``cases/ready``. The submission cannot write into that folder (a read-only mount in the
   sandbox; a folder owned by the grader when the submission runs as ``nobody``),
5. runs each check in a **process of its own**, forked from the loaded state, in a fresh work folder that is
   removed when the check ends: the check marks itself as started, calls the probe in
   :mod:`spinup_lite.grade.probes` on its inputs and writes what came back with
   :mod:`spinup_lite.grade.transport`. So nothing one check does (patched functions, global state, files in
   its work folder) is there for the next one. When a check's process dies, this process writes down how
   (``crash_N``) and goes on with the next check.

It never decides pass or fail: the comparison happens in the parent, on the data written here. Anything the
submission prints goes to a log file, not to the result channel, so printed noise cannot corrupt a result.
"""
import json
import os
import re
import shutil
import sys
import traceback

# Names of the result files in the job folder (the parent reads the same names).
LOAD_MESSAGE = "load"
# The folder of the job folder where the grader puts the checks' inputs, and the file it creates when all are there.
CASES_FOLDER = "cases"
CASES_READY = "ready"
CASES_POLL_SECONDS = 0.005


def started_marker(index):
    return "started_%d" % index


def case_message(index):
    return "case_%d" % index


def result_message(index):
    return "result_%d" % index


def crash_message(index):
    """Written by the runner when check ``index``'s process died without a result (its exit status)."""
    return "crash_%d" % index


class WriteGuard:
    """An audit hook that keeps the submission inside its job folder, as far as Python's audit events reach.

    Blocked (raises ``PermissionError`` inside the submission, and records the attempt so the parent gives
    the check 0 points): opening a file for writing, creating, removing, renaming, truncating or copying onto
    any path outside ``writable_roots`` (``os.devnull`` excepted) or inside ``read_only_roots`` (the checks'
    inputs); opening or listing another process's files
    under ``/proc/<pid>`` (its memory, environment, open files); calling ``resource.setrlimit``.

    An audit hook cannot be removed once added, but it only sees what goes through Python's audited calls in
    this process (not C code, ctypes or other processes: starting processes stays allowed, because libraries
    such as MuJoCo's GLFW binding start helper processes when they load). Where bubblewrap is available the
    operating system refuses those too (:mod:`spinup_lite.grade.isolation`); otherwise the parent compares
    the grader's files and the folders on its import path before and after each run (see ``sandbox``).
    """

    _PATH_EVENTS = {  # event -> positions of the path arguments that would be changed
        "os.remove": (0,), "os.rmdir": (0,), "os.rename": (0, 1), "os.truncate": (0,), "os.chmod": (0,),
        "os.chown": (0,), "os.link": (1,), "os.symlink": (1,), "os.mkdir": (0,), "os.utime": (0,),
        "shutil.copyfile": (1,), "shutil.copytree": (1,), "shutil.move": (0, 1), "shutil.rmtree": (0,),
        "os.setxattr": (0,), "os.removexattr": (0,),
    }
    _LIST_EVENTS = ("os.listdir", "os.scandir")
    _WRITE_FLAGS = os.O_WRONLY | os.O_RDWR | os.O_APPEND | os.O_CREAT | os.O_TRUNC
    _PROC_PID = re.compile(r"^/proc/(\d+)(/|$)")

    def __init__(self, writable_roots, package_root, read_only_roots=()):
        self.writable_roots = [os.path.realpath(root) for root in writable_roots]
        self.read_only_roots = [os.path.realpath(root) for root in read_only_roots]   # inside writable ones
        self.package_root = os.path.realpath(package_root)
        self.attempts = []

    @staticmethod
    def _real(path):
        if isinstance(path, int):          # a file descriptor: already opened, so already checked
            return None
        try:
            return os.path.realpath(os.fsdecode(path))
        except (TypeError, ValueError):
            return None

    @staticmethod
    def _inside(path, root):
        return path == root or path.startswith(root + os.sep)

    def _refuse(self, what):
        self.attempts.append(what)
        raise PermissionError("the grader blocked this: " + what)

    def _check_write(self, path, event):
        real = self._real(path)
        if real is not None and any(self._inside(real, r) for r in self.read_only_roots):
            self._refuse("your code tried to change the grader's inputs for the checks: %s (%s)"
                         % (os.fsdecode(path), event))
        if real is None or real == os.devnull or any(self._inside(real, r) for r in self.writable_roots):
            return
        if self._inside(real, self.package_root):
            self._refuse("your code tried to write to the grader's file %s (%s)" % (os.fsdecode(path), event))
        self._refuse("your code tried to write outside its temporary folder: %s (%s)" % (os.fsdecode(path), event))

    def _check_proc(self, path):
        """Refuse /proc/<pid>/... of any process but this one (the grader's memory, environment, open files)."""
        if isinstance(path, int):
            return
        try:
            text = os.path.abspath(os.fsdecode(path))
        except (TypeError, ValueError):
            return
        match = self._PROC_PID.match(text)
        if match and int(match.group(1)) != os.getpid():
            self._refuse("your code tried to look into another process: %s" % text)

    def __call__(self, event, args):
        if event == "open":
            path, mode, flags = args
            if path is None:
                return
            self._check_proc(path)
            writing = any(c in mode for c in "wax+") if isinstance(mode, str) else bool(flags & self._WRITE_FLAGS)
            if writing:
                self._check_write(path, "open")
        elif event in self._PATH_EVENTS:
            for position in self._PATH_EVENTS[event]:
                if position < len(args) and args[position] is not None:
                    self._check_write(args[position], event)
        elif event in self._LIST_EVENTS:
            if args and args[0] is not None:
                self._check_proc(args[0])
        elif event == "resource.setrlimit":
            self._refuse("your code tried to change the sandbox's resource limits")


def describe_exception(exc, submission_path=None):
    """One or two lines for a student: the exception, and where in their code it was raised.

    Returns:
        dict with ``kind`` ("memory" for running out of memory, else "exception") and ``text``.
    """
    text = "%s: %s" % (type(exc).__name__, exc) if str(exc) else type(exc).__name__
    if isinstance(exc, SystemExit):
        text = "your code called sys.exit(%r)" % (exc.code,)
    kind = "exception"
    lowered = str(exc).lower()
    if isinstance(exc, MemoryError) or "can't allocate memory" in lowered or "bad_alloc" in lowered \
            or "not enough memory" in lowered:
        kind = "memory"
    # The innermost frame that belongs to the submission is the most useful place to point at.
    # For notebook objects, the best guess is the innermost frame outside the grader and installed libraries.
    where = None
    for frame in traceback.extract_tb(exc.__traceback__):
        if submission_path is not None:
            if os.path.realpath(frame.filename) == submission_path:
                where = frame
        elif "site-packages" not in frame.filename and "spinup_lite" + os.sep not in frame.filename \
                and not frame.filename.startswith(sys.base_prefix):
            where = frame
    if where is not None:
        text += "\n(raised at %s, line %d, in %s)" % (os.path.basename(where.filename), where.lineno, where.name)
    return dict(kind=kind, text=text)


def load_submission(job_dir, submission):
    """Return the submission's names as a dict: a file's module globals, or the unpickled notebook objects.

    A file is the grader's copy in the job folder, imported as a module named ``submission``; no folder is
    added to the import path (the student's folder could hold anything, even a module named like a library).
    """
    if submission["kind"] == "file":
        import importlib.util
        spec = importlib.util.spec_from_file_location("submission", submission["path"])
        module = importlib.util.module_from_spec(spec)
        sys.modules["submission"] = module
        spec.loader.exec_module(module)   # runs the file, but not its `if __name__ == "__main__":` block
        return vars(module)
    import pickle                          # cloudpickle's output is read by plain pickle (cloudpickle installed)
    with open(os.path.join(job_dir, "submission.pkl"), "rb") as f:
        return dict(pickle.load(f))


def submission_path_of(job):
    """The real path of the submission's file in the job folder, or None for notebook objects."""
    path = job["submission"].get("path")
    return os.path.realpath(path) if path else None


def load_and_report(job_dir, job, guard):
    """Load the submission and write the load message (with what ``guard`` refused meanwhile).

    Returns:
        the submission's names (see :func:`load_submission`), or None when loading failed (the message says why).
    """
    from spinup_lite.grade import transport

    try:
        namespace = load_submission(job_dir, job["submission"])
    except BaseException as exc:  # noqa: B036 -- anything, including SystemExit, is the submission's fault
        error = describe_exception(exc, submission_path_of(job))
        transport.write_message(job_dir, LOAD_MESSAGE, dict(ok=False, error=error, guard=list(guard.attempts)))
        return None
    transport.write_message(job_dir, LOAD_MESSAGE, dict(ok=True, guard=list(guard.attempts)))
    return namespace


def run_check(job_dir, job, index, namespace, guard, submission_path):
    """Run check ``index`` in this (freshly forked) process, in its own work folder, and write its result."""
    from spinup_lite.grade import probes, transport

    work_dir = os.path.join(job_dir, "work_%d" % index)
    os.makedirs(os.path.join(work_dir, "tmp"))
    os.chdir(work_dir)
    os.environ["TMPDIR"] = os.path.join(work_dir, "tmp")
    import tempfile
    tempfile.tempdir = None                # tempfile reads TMPDIR again
    del guard.attempts[:]                  # attempts made at load time were reported with the load
    with open(os.path.join(job_dir, started_marker(index)), "w"):
        pass
    options, arrays = transport.read_message(os.path.join(job_dir, CASES_FOLDER), case_message(index))
    try:
        meta, outputs = probes.PROBES[job["checks"][index]["probe"]](namespace, options, arrays, work_dir)
        meta = dict(ok=True, meta=meta)
    except BaseException as exc:  # noqa: B036 -- anything, including SystemExit, is the submission's fault
        meta, outputs = dict(ok=False, error=describe_exception(exc, submission_path)), {}
    meta["guard"] = list(guard.attempts)
    transport.write_message(job_dir, result_message(index), meta, outputs)


def run_checks(job_dir, job, indices, namespace, guard, submission_path):
    """Run each check in a child process of its own (``os.fork``), one after the other."""
    from spinup_lite.grade import transport

    for index in indices:
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:
            status = 0
            try:
                run_check(job_dir, job, index, namespace, guard, submission_path)
            except BaseException:  # noqa: B036 -- e.g. the result could not be written
                traceback.print_exc()
                status = 70
            finally:
                sys.stdout.flush()
                sys.stderr.flush()
                os._exit(status)   # never return into this loop, whatever the submission did
        _, wait_status = os.waitpid(pid, 0)
        if not transport.has_message(job_dir, result_message(index)):
            transport.write_message(job_dir, crash_message(index),
                                    dict(returncode=os.waitstatus_to_exitcode(wait_status)))
        shutil.rmtree(os.path.join(job_dir, "work_%d" % index), ignore_errors=True)


def wait_for_cases(job_dir):
    """Return once the grader has written every check's inputs (it kills this process if that never happens)."""
    import time
    ready = os.path.join(job_dir, CASES_FOLDER, CASES_READY)
    while not os.path.exists(ready):
        time.sleep(CASES_POLL_SECONDS)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    job_dir, indices = argv[0], [int(i) for i in argv[1].split(",")]
    with open(os.path.join(job_dir, "job.json")) as f:
        job = json.load(f)

    import resource
    limit = int(job["memory_limit_bytes"])
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    import torch
    torch.set_num_threads(1)
    from spinup_lite.grade import probes, transport  # noqa: F401 -- imported before the submission can interfere

    guard = WriteGuard([job_dir], job["package_root"], read_only_roots=[os.path.join(job_dir, CASES_FOLDER)])
    sys.addaudithook(guard)
    submission_path = submission_path_of(job)
    namespace = load_and_report(job_dir, job, guard)
    if namespace is None:
        return 0
    wait_for_cases(job_dir)
    run_checks(job_dir, job, indices, namespace, guard, submission_path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
