"""The sandboxed side of the grader: ``python -m spinup_lite.grade.runner JOB_DIR INDICES``.

This module runs in a **separate process** started by :mod:`spinup_lite.grade.sandbox`. It

1. caps its own address space (``RLIMIT_AS``) before importing torch,
2. installs an audit hook (:class:`WriteGuard`) that refuses writes to the package's own files, new
   processes and changes of resource limits,
3. loads the submission (a file imported as a module, or a cloudpickled namespace from a notebook),
4. for each check index: marks it as started, calls the probe in :mod:`spinup_lite.grade.probes` on the
   check's inputs, and writes what came back with :mod:`spinup_lite.grade.transport`.

It never decides pass or fail: the comparison happens in the parent, on the data written here. Anything the
submission prints goes to a log file, not to the result channel, so printed noise cannot corrupt a result.
"""
import json
import os
import sys
import traceback

# Names of the result files in the job folder (the parent reads the same names).
LOAD_MESSAGE = "load"


def started_marker(index):
    return "started_%d" % index


def case_message(index):
    return "case_%d" % index


def result_message(index):
    return "result_%d" % index


class WriteGuard:
    """An audit hook that blocks the submission from changing the grader or escaping the sandbox.

    Blocked (raises ``PermissionError`` inside the submission, and records the attempt so the parent gives
    the check 0 points): opening a file for writing, removing, renaming, truncating or copying onto any path
    under one of ``protected_roots``; calling ``resource.setrlimit``.

    An audit hook cannot be removed once added, but it only sees what goes through Python's audited calls in
    this process (not C code writing files directly, not other processes: starting processes stays allowed,
    because libraries such as MuJoCo's GLFW binding start helper processes when they load). So the parent
    also compares the grader's files before and after each run and restores them (see ``sandbox``), and it
    kills the child's whole process group when the child is done.
    """

    _PATH_EVENTS = {  # event -> positions of the path arguments that would be changed
        "os.remove": (0,), "os.rmdir": (0,), "os.rename": (0, 1), "os.truncate": (0,), "os.chmod": (0,),
        "os.chown": (0,), "os.link": (1,), "os.symlink": (1,), "os.mkdir": (0,), "os.utime": (0,),
        "shutil.copyfile": (1,), "shutil.copytree": (1,), "shutil.move": (0, 1), "shutil.rmtree": (0,),
        "os.setxattr": (0,), "os.removexattr": (0,),
    }
    _WRITE_FLAGS = os.O_WRONLY | os.O_RDWR | os.O_APPEND | os.O_CREAT | os.O_TRUNC

    def __init__(self, protected_roots):
        self.protected_roots = [os.path.realpath(root) for root in protected_roots]
        self.attempts = []

    def _protected(self, path):
        if isinstance(path, int):          # a file descriptor: already opened, so already checked
            return False
        try:
            real = os.path.realpath(os.fsdecode(path))
        except (TypeError, ValueError):
            return False
        return any(real == root or real.startswith(root + os.sep) for root in self.protected_roots)

    def _refuse(self, what):
        self.attempts.append(what)
        raise PermissionError("the grader blocked this: " + what)

    def __call__(self, event, args):
        if event == "open":
            path, mode, flags = args
            writing = any(c in mode for c in "wax+") if isinstance(mode, str) else bool(flags & self._WRITE_FLAGS)
            if writing and self._protected(path):
                self._refuse("your code tried to write to the grader's file %s" % os.fsdecode(path))
        elif event in self._PATH_EVENTS:
            for position in self._PATH_EVENTS[event]:
                if position < len(args) and args[position] is not None and self._protected(args[position]):
                    self._refuse("your code tried to change the grader's file %s (%s)"
                                 % (os.fsdecode(args[position]), event))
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
    """Return the submission's names as a dict: a file's module globals, or the unpickled notebook objects."""
    if submission["kind"] == "file":
        import importlib.util
        path = submission["path"]
        # The student's folder goes on the path so that the file can import its neighbours.
        sys.path.insert(0, os.path.dirname(path))
        spec = importlib.util.spec_from_file_location("submission", path)
        module = importlib.util.module_from_spec(spec)
        sys.modules["submission"] = module
        spec.loader.exec_module(module)   # runs the file, but not its `if __name__ == "__main__":` block
        return vars(module)
    import pickle                          # cloudpickle's output is read by plain pickle (cloudpickle installed)
    with open(os.path.join(job_dir, "submission.pkl"), "rb") as f:
        return dict(pickle.load(f))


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
    from spinup_lite.grade import probes, transport

    guard = WriteGuard(job["protected_roots"])
    sys.addaudithook(guard)
    submission_path = job["submission"].get("path")
    submission_path = os.path.realpath(submission_path) if submission_path else None

    try:
        namespace = load_submission(job_dir, job["submission"])
    except BaseException as exc:  # noqa: B036 -- anything, including SystemExit, is the submission's fault
        error = describe_exception(exc, submission_path)
        error["guard"] = list(guard.attempts)
        transport.write_message(job_dir, LOAD_MESSAGE, dict(ok=False, error=error))
        return 0
    transport.write_message(job_dir, LOAD_MESSAGE, dict(ok=True, guard=list(guard.attempts)))

    for index in indices:
        check = job["checks"][index]
        with open(os.path.join(job_dir, started_marker(index)), "w"):
            pass
        options, arrays = transport.read_message(job_dir, case_message(index))
        work_dir = os.path.join(job_dir, "work_%d" % index)
        os.makedirs(work_dir, exist_ok=True)
        del guard.attempts[:]
        try:
            meta, outputs = probes.PROBES[check["probe"]](namespace, options, arrays, work_dir)
            meta = dict(ok=True, meta=meta)
        except BaseException as exc:  # noqa: B036
            meta, outputs = dict(ok=False, error=describe_exception(exc, submission_path)), {}
        meta["guard"] = list(guard.attempts)
        transport.write_message(job_dir, result_message(index), meta, outputs)
    return 0


if __name__ == "__main__":
    sys.exit(main())
