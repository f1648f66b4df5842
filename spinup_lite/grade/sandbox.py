"""The grader's side of the sandbox: run a submission's checks in a child process, with limits.

:func:`run_in_sandbox` starts ``python -m spinup_lite.grade.runner`` in a new process group, watches which
check it is working on (the runner leaves a marker file when it starts one) and kills the whole group when a
check runs past its time limit. When the child dies in the middle of a check (a crash, ``os._exit``, a
timeout), that check gets a message saying so and a fresh child carries on with the remaining checks, so one
bad check never costs the others.

Data comes back through files (:mod:`spinup_lite.grade.transport`), never through the child's stdout, so
whatever the submission prints cannot corrupt a result. The grader's own files are fingerprinted before each
child starts and compared afterwards; if a submission managed to change them despite the runner's audit hook,
they are restored and the checks of that run get 0 points.
"""
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field

import cloudpickle

import spinup_lite
from spinup_lite.grade import runner, transport

PACKAGE_ROOT = os.path.dirname(os.path.abspath(spinup_lite.__file__))
# The grader's own files: fingerprinted around every child run and restored if a submission changed them.
# (Only this folder, never the rest of the package, so that restoring can't undo anyone else's edits.)
GRADER_ROOT = os.path.dirname(os.path.abspath(__file__))
POLL_SECONDS = 0.05


@dataclass
class Outcome:
    """What happened to one check in the sandbox.

    ``status`` is ``"ok"`` (the probe returned; ``meta`` and ``arrays`` hold what it sent back) or one of
    ``"error"``, ``"memory"``, ``"timeout"``, ``"crash"``, ``"load_error"``, ``"tampered"``, with ``message``
    saying what went wrong in words a student can act on.
    """
    status: str
    message: str = ""
    meta: dict = field(default_factory=dict)
    arrays: dict = field(default_factory=dict)


class FileSnapshot:
    """The contents of every file under a folder, to notice (and undo) changes made by a submission."""

    def __init__(self, root):
        self.root = root
        self.files = self._read()

    def _read(self):
        contents = {}
        for folder, dirs, names in os.walk(self.root):
            dirs[:] = [d for d in dirs if d != "__pycache__"]
            for name in names:
                path = os.path.join(folder, name)
                with open(path, "rb") as f:
                    contents[path] = f.read()
        return contents

    @staticmethod
    def _digest(contents):
        return {path: hashlib.sha256(data).hexdigest() for path, data in contents.items()}

    def changed_files(self):
        """Paths that were modified, removed or added since the snapshot."""
        before, now = self._digest(self.files), self._digest(self._read())
        return sorted(path for path in set(before) | set(now) if before.get(path) != now.get(path))

    def restore(self):
        """Put every file back as it was and remove files that were added.

        The changed versions are first copied to a new temporary folder (returned), so that nothing is lost
        if the change was not the submission's (someone editing the grader while it runs).
        """
        backup_dir = tempfile.mkdtemp(prefix="spinup_lite_grade_changed_")
        for path in self.changed_files():
            if os.path.isfile(path):
                shutil.copy(path, os.path.join(backup_dir, os.path.relpath(path, self.root).replace(os.sep, "__")))
            if path in self.files:
                os.makedirs(os.path.dirname(path), exist_ok=True)
                with open(path, "wb") as f:
                    f.write(self.files[path])
            elif os.path.isfile(path):
                os.remove(path)
        return backup_dir


def _signal_name(returncode):
    try:
        return signal.Signals(-returncode).name
    except ValueError:
        return "signal %d" % -returncode


def _log_tail(path, max_lines=6, max_chars=600):
    """The last lines the child wrote to stderr/stdout, for crash messages."""
    try:
        with open(path, errors="replace") as f:
            text = f.read()
    except OSError:
        return ""
    tail = "\n".join(text.strip().splitlines()[-max_lines:])
    return tail[-max_chars:]


def _crash_message(returncode, log_path, memory_limit_gb):
    if returncode is None:
        return "the process running your code disappeared"
    if returncode < 0:
        name = _signal_name(returncode)
        text = "your code crashed the process running it (killed by %s)" % name
        if name == "SIGSEGV":
            text += "; a segmentation fault usually means memory was used wrongly, e.g. in a C extension"
        elif name == "SIGKILL":
            text += "; it may have used more than the %.1f GB memory limit" % memory_limit_gb
    else:
        text = ("the process running your code exited with status %d in the middle of the check (did it call "
                "os._exit or sys.exit at import?)" % returncode)
    tail = _log_tail(log_path)
    if tail:
        text += "\nlast output:\n" + tail
    return text


def _error_outcome(error, memory_limit_gb):
    if error["kind"] == "memory":
        return Outcome("memory", "your code ran out of memory: the sandbox allows %.1f GB of address space\n%s"
                       % (memory_limit_gb, error["text"]))
    return Outcome("error", "your code raised an exception: " + error["text"])


def _child_env():
    env = dict(os.environ)
    # One thread each: the child shares the machine's cores, and fewer threads need less address space.
    env.update(OMP_NUM_THREADS="1", MKL_NUM_THREADS="1", PYTHONDONTWRITEBYTECODE="1", PYTHONUNBUFFERED="1")
    # The child must import this very copy of spinup_lite, even when it is not pip-installed.
    env["PYTHONPATH"] = os.pathsep.join([os.path.dirname(PACKAGE_ROOT)] +
                                        [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    return env


def _kill_group(proc):
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    proc.wait()


def _run_child(job_dir, indices, time_limits, startup_time_limit, log_path):
    """Run one child on ``indices`` (in order); return ``(returncode, timed_out_index_or_None, startup_timeout)``.

    A check's clock starts when the runner marks it as started; loading (imports plus the submission's own
    top-level code) has its own limit, ``startup_time_limit``.
    """
    with open(log_path, "ab") as log:
        proc = subprocess.Popen([sys.executable, "-m", "spinup_lite.grade.runner", job_dir,
                                 ",".join(str(i) for i in indices)],
                                stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                                env=_child_env(), start_new_session=True)
    started_at, current, current_since = time.monotonic(), None, None
    try:
        while proc.poll() is None:
            now = time.monotonic()
            running = [i for i in indices if os.path.exists(os.path.join(job_dir, runner.started_marker(i)))
                       and not transport.has_message(job_dir, runner.result_message(i))]
            if running and running[0] != current:
                current, current_since = running[0], now
            if current is None and not transport.has_message(job_dir, runner.LOAD_MESSAGE):
                if now - started_at > startup_time_limit:
                    _kill_group(proc)
                    return proc.returncode, None, True
            elif current is not None and now - current_since > time_limits[current]:
                _kill_group(proc)
                return proc.returncode, current, False
            time.sleep(POLL_SECONDS)
    except BaseException:
        _kill_group(proc)      # e.g. Ctrl-C in the parent: never leave the child running
        raise
    # The child is done; anything it may have left running in its group goes too.
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    return proc.returncode, None, False


def run_in_sandbox(submission, cases, probes, time_limits, *, memory_limit_gb=3.0, startup_time_limit=60.0,
                   keep_dir=None):
    """Run every check of a submission in child processes and return one :class:`Outcome` per check.

    Args:
        submission (dict): ``{"kind": "file", "path": PATH}`` or ``{"kind": "objects", "objects": {name:
            obj}}`` (sent to the child with cloudpickle).
        cases (list of dict): each check's inputs (numpy arrays and JSON-able options).
        probes (list of str): for each check, the name of the function in ``probes.PROBES`` that calls the
            submission.
        time_limits (list of float): seconds each check may take once started.
        memory_limit_gb (float): address-space cap of the child (``RLIMIT_AS``). torch itself needs about
            1 GB of address space.
        startup_time_limit (float): seconds for the child to import torch and load the submission.
        keep_dir (str or None): use this folder for the job files (for debugging and tests) instead of a
            temporary one that is deleted afterwards.

    Returns:
        list of :class:`Outcome`, in the order of ``cases``.
    """
    job_dir = keep_dir or tempfile.mkdtemp(prefix="spinup_lite_grade_")
    os.makedirs(job_dir, exist_ok=True)
    try:
        return _run_all(job_dir, submission, cases, probes, time_limits, memory_limit_gb, startup_time_limit)
    finally:
        if keep_dir is None:
            shutil.rmtree(job_dir, ignore_errors=True)


def _run_all(job_dir, submission, cases, probes, time_limits, memory_limit_gb, startup_time_limit):
    if submission["kind"] == "objects":
        with open(os.path.join(job_dir, "submission.pkl"), "wb") as f:
            cloudpickle.dump(submission["objects"], f)
        submission_spec = dict(kind="pickle")
    else:
        submission_spec = dict(kind="file", path=os.path.abspath(submission["path"]))
    job = dict(submission=submission_spec, checks=[dict(probe=p) for p in probes],
               memory_limit_bytes=int(memory_limit_gb * 2 ** 30), protected_roots=[PACKAGE_ROOT])
    with open(os.path.join(job_dir, "job.json"), "w") as f:
        json.dump(job, f)
    for index, case in enumerate(cases):
        options, arrays = transport.split_case(case)
        transport.write_message(job_dir, runner.case_message(index), options, arrays)

    outcomes = [None] * len(cases)
    pending = list(range(len(cases)))
    attempt = 0
    while pending:
        attempt += 1
        # Each child gets a fresh log and fresh markers, so a retry never sees the previous child's files.
        for name in os.listdir(job_dir):
            if name.startswith(("started_", runner.LOAD_MESSAGE + ".")):
                os.remove(os.path.join(job_dir, name))
        log_path = os.path.join(job_dir, "child_%d.log" % attempt)
        snapshot = FileSnapshot(GRADER_ROOT)
        returncode, timed_out, startup_timeout = _run_child(job_dir, pending, time_limits, startup_time_limit,
                                                            log_path)
        changed = snapshot.changed_files()
        if changed:
            backup_dir = snapshot.restore()
            print("spinup_lite.grade: warning: the grader's files changed while a submission ran: %s; they were "
                  "restored (the changed versions are in %s)" % (", ".join(changed), backup_dir), file=sys.stderr)

        if startup_timeout:
            message = ("loading your code took more than %g s (an endless loop at the top level of the file?)"
                       % startup_time_limit)
            for index in pending:
                outcomes[index] = Outcome("timeout", message)
            break
        if transport.has_message(job_dir, runner.LOAD_MESSAGE):
            load, _ = transport.read_message(job_dir, runner.LOAD_MESSAGE)
        else:
            load = None
        if load is None or not load["ok"]:
            if load is None:
                message = "loading your code failed: " + _crash_message(returncode, log_path, memory_limit_gb)
            else:
                message = "loading your code failed: " + load["error"]["text"]
            for index in pending:
                outcomes[index] = Outcome("load_error", message)
            break

        finished = []
        for index in pending:
            if not transport.has_message(job_dir, runner.result_message(index)):
                break
            meta, arrays = transport.read_message(job_dir, runner.result_message(index))
            if meta["guard"]:
                outcomes[index] = Outcome("tampered", "0 points: " + "; ".join(meta["guard"]))
            elif meta["ok"]:
                outcomes[index] = Outcome("ok", meta=meta["meta"], arrays=arrays)
            else:
                outcomes[index] = _error_outcome(meta["error"], memory_limit_gb)
            finished.append(index)
        if changed:
            names = ", ".join(os.path.relpath(p, os.path.dirname(PACKAGE_ROOT)) for p in changed[:3])
            for index in finished:
                outcomes[index] = Outcome("tampered", "0 points: the grader's files were changed while your code "
                                          "ran (%s); they have been restored" % names)
        rest = [i for i in pending if i not in finished]
        if not rest:
            break
        failed = rest[0]
        if timed_out == failed:
            outcomes[failed] = Outcome("timeout", "your code took longer than the %g s time limit of this check "
                                       "(an endless loop, or a very slow computation?)" % time_limits[failed])
        else:
            outcomes[failed] = Outcome("crash", _crash_message(returncode, log_path, memory_limit_gb))
        if changed:
            outcomes[failed] = Outcome("tampered", "0 points: the grader's files were changed while your code ran; "
                                       "they have been restored")
        pending = rest[1:]
    return outcomes
