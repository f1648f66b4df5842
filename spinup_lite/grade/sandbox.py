"""The grader's side of the sandbox: run a submission's checks in a child process, with limits.

:func:`run_in_sandbox` copies the submission into a fresh temporary job folder, starts the runner
(:mod:`spinup_lite.grade.runner`) in a new process group under the isolation chosen by
:mod:`spinup_lite.grade.isolation` (bubblewrap when it works here: the file system read-only except the job
folder, the grader's process out of sight), and only then makes the checks' inputs and writes them into the
job's ``cases`` folder (read-only for the runner), so that the two processes import torch side by side
instead of one after the other; the runner loads the submission meanwhile and waits for ``cases/ready``.
It watches which check the runner is working on (each check leaves a marker
file when it starts) and kills the whole group when a check runs past its time limit. The runner runs each
check in a process of its own; when one dies in the middle of a check (a crash, ``os._exit``), the runner says
so and carries on; after a timeout a fresh child carries on with the remaining checks, so one bad check never
costs the others. The job folder is removed at the end.

Data comes back through files (:mod:`spinup_lite.grade.transport`), never through the child's stdout, so
whatever the submission prints cannot corrupt a result. The grader's own files are fingerprinted before each
child starts and compared afterwards; if a submission managed to change them despite everything, they are
restored and the checks of that run get 0 points. Without bubblewrap, the folders that decide what Python
imports (the folder the grader was started from, those on its ``sys.path``, the user site) are watched the
same way (:class:`ImportPathWatch`).
"""
import hashlib
import json
import os
import shutil
import signal
import site
import stat
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field

import cloudpickle

import spinup_lite
from spinup_lite.grade import isolation as isolation_module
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


class ImportPathWatch:
    """The modules and ``.pth`` files in the folders that decide what Python imports, to notice new ones.

    Used when submissions are not isolated (:mod:`spinup_lite.grade.isolation`): a submission that drops a
    ``numpy.py`` into the folder the grader was started from, or a ``.pth`` file into site-packages, would
    otherwise change what the next program imports. Only importable things are watched (``*.py``, ``*.pth``,
    extension modules, and packages' ``__init__.py`` one level down), at the top of each folder, so that files
    other programs create meanwhile (data, logs) are left alone.
    """

    SUFFIXES = (".py", ".pyc", ".pth", ".so", ".pyd")

    def __init__(self, folders=None):
        self.folders = sorted({os.path.realpath(f) for f in (folders or self.default_folders())})
        self.before = self._scan()

    @staticmethod
    def default_folders():
        """The grader's start folder, every folder on its import path, site-packages, the user site."""
        folders = [os.getcwd(), os.path.dirname(PACKAGE_ROOT)]
        folders += [p or os.getcwd() for p in sys.path if os.path.isdir(p or os.getcwd())]
        folders += list(site.getsitepackages()) + [site.getusersitepackages()]
        return folders

    def _scan(self):
        found = {}
        for folder in self.folders:
            try:
                entries = list(os.scandir(folder))
            except OSError:
                continue
            for entry in entries:
                try:
                    if entry.is_dir(follow_symlinks=False):
                        path = os.path.join(entry.path, "__init__.py")
                        info = os.stat(path, follow_symlinks=False)
                    elif entry.name.endswith(self.SUFFIXES):
                        path, info = entry.path, entry.stat(follow_symlinks=False)
                    else:
                        continue
                except OSError:
                    continue
                found[path] = (info.st_mtime_ns, info.st_size)
        return found

    def changes(self):
        """``(added, changed)``: lists of paths that appeared, or changed, since the watch started."""
        now = self._scan()
        added = sorted(p for p in now if p not in self.before)
        changed = sorted(p for p in now if p in self.before and now[p] != self.before[p])
        return added, changed

    def move_away(self, paths):
        """Move ``paths`` (files, or packages for an ``__init__.py``) into a new temporary folder; return it."""
        backup_dir = tempfile.mkdtemp(prefix="spinup_lite_grade_moved_")
        for number, path in enumerate(paths):
            source = os.path.dirname(path) if os.path.basename(path) == "__init__.py" else path
            target = os.path.join(backup_dir, "%d_%s" % (number, os.path.basename(source)))
            try:
                shutil.move(source, target)
            except OSError:
                pass
        return backup_dir


def _signal_name(returncode):
    try:
        return signal.Signals(-returncode).name
    except ValueError:
        return "signal %d" % -returncode


def _log_tail(path, max_lines=6, max_chars=600):
    """The last lines the child wrote to stderr/stdout, for crash messages, each quoted with ``| ``.

    The log lies in the job folder, where the submission may have replaced it by a link (to a device or another
    file), so it is read only if it is still a plain file, and only its end.
    """
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    except OSError:
        return ""
    with os.fdopen(fd, "rb") as f:
        info = os.fstat(f.fileno())
        if not stat.S_ISREG(info.st_mode):
            return ""
        f.seek(max(0, info.st_size - 8 * max_chars))
        text = f.read().decode(errors="replace")
    tail = "\n".join(text.strip().splitlines()[-max_lines:])[-max_chars:]
    return "\n".join("| " + line for line in tail.splitlines())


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
    text = str(error.get("text"))
    if error.get("kind") == "memory":
        return Outcome("memory", "your code ran out of memory: the sandbox allows %.1f GB of address space\n%s"
                       % (memory_limit_gb, text))
    return Outcome("error", "your code raised an exception: " + text)


def _kill_group(proc):
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    proc.wait()


def _check_is_running(job_dir, index):
    return os.path.exists(os.path.join(job_dir, runner.started_marker(index))) and not (
        transport.has_message(job_dir, runner.result_message(index))
        or transport.has_message(job_dir, runner.crash_message(index)))


class CasesFolder:
    """The job's ``cases`` folder: made by the grader before any child starts, written only by the grader.

    It is written through a descriptor opened when the folder was made, never through its path, and with
    :func:`transport.atomic_write` (no link is ever followed), because a submission already runs in the job
    folder while the cases are written. The runner sees it read-only (:meth:`Isolation.command`'s
    ``read_only``); it stays owned by the grader's user, so a submission running as ``nobody`` cannot write
    into it either.
    """

    def __init__(self, job_dir):
        self.path = os.path.join(job_dir, runner.CASES_FOLDER)
        os.mkdir(self.path)
        self.fd = os.open(self.path, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW)
        os.fchmod(self.fd, 0o755)        # readable by the sandbox's user, whatever the umask
        self.ready = False

    def write(self, cases):
        """Write each check's inputs, then the ``ready`` marker the runner waits for."""
        for index, case in enumerate(cases):
            options, arrays = transport.split_case(case)
            transport.write_message(self.path, runner.case_message(index), options, arrays, dir_fd=self.fd)
        transport.atomic_write(self.path, runner.CASES_READY, b"", dir_fd=self.fd)
        self.ready = True

    def close(self):
        os.close(self.fd)


def _run_child(isolation, job_dir, indices, time_limits, startup_time_limit, log_path, cases_folder, make_cases):
    """Run one child on ``indices`` (in order); return ``(returncode, timed_out_index_or_None, startup_timeout)``.

    Once the child is started, and before watching it, ``make_cases()`` makes the checks' inputs, which go
    into ``cases_folder`` (unless an earlier child already had them). A check's clock starts when the runner
    marks it as started; loading (imports plus the submission's own top-level code) has its own limit,
    ``startup_time_limit``, counted from the child's start.
    """
    command = isolation.command(PACKAGE_ROOT, job_dir, [job_dir, ",".join(str(i) for i in indices)],
                                read_only=[cases_folder.path])
    with open(log_path, "ab") as log:
        proc = subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                                env=isolation.env(job_dir), cwd=job_dir, start_new_session=True)
    started_at, current, current_since = time.monotonic(), None, None
    try:
        if not cases_folder.ready:
            cases_folder.write(make_cases())
        while proc.poll() is None:
            now = time.monotonic()
            running = [i for i in indices if _check_is_running(job_dir, i)]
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
                   keep_dir=None, isolation=None):
    """Run every check of a submission in child processes and return one :class:`Outcome` per check.

    Args:
        submission (dict): ``{"kind": "file", "path": PATH}`` or ``{"kind": "objects", "objects": {name:
            obj}}`` (sent to the child with cloudpickle).
        cases (list of dict, or a callable returning one): each check's inputs (numpy arrays and JSON-able
            options). A callable is called once, right after the sandboxed process has started, so that what it
            imports (torch) is imported while that process imports its own.
        probes (list of str): for each check, the name of the function in ``probes.PROBES`` that calls the
            submission.
        time_limits (list of float): seconds each check may take once started.
        memory_limit_gb (float): address-space cap of the child (``RLIMIT_AS``). torch itself needs about
            1 GB of address space.
        startup_time_limit (float): seconds for the child to import torch and load the submission.
        keep_dir (str or None): use this folder for the job files (for debugging and tests) instead of a
            temporary one that is deleted afterwards.
        isolation (isolation.Isolation or None): how to wall off the child; None chooses
            (:func:`spinup_lite.grade.isolation.choose`).

    Returns:
        list of :class:`Outcome`, in the order of ``cases``.
    """
    isolation = isolation or isolation_module.choose(PACKAGE_ROOT)
    make_cases = cases if callable(cases) else (lambda: cases)
    job_dir = os.path.realpath(keep_dir or tempfile.mkdtemp(prefix="spinup_lite_grade_"))
    os.makedirs(job_dir, exist_ok=True)
    try:
        return _run_all(isolation, job_dir, submission, make_cases, probes, time_limits, memory_limit_gb,
                        startup_time_limit)
    finally:
        if keep_dir is None:
            _remove_tree(job_dir)


def _remove_tree(path):
    """Remove the job folder, also where the submission took away permissions inside it."""
    def make_writable_and_retry(function, failed_path, _):
        try:
            os.chmod(os.path.dirname(failed_path), 0o700)
            os.chmod(failed_path, 0o700)
            function(failed_path)
        except OSError:
            pass
    shutil.rmtree(path, onerror=make_writable_and_retry)


def _write_job(isolation, job_dir, submission, probes, memory_limit_gb):
    """The job folder: the submission (a copy of the file, or the pickled objects), job.json, and the empty
    cases folder (returned, a :class:`CasesFolder`: the cases come once the child has started)."""
    if submission["kind"] == "objects":
        with open(os.path.join(job_dir, "submission.pkl"), "wb") as f:
            cloudpickle.dump(submission["objects"], f)
        submission_spec = dict(kind="pickle")
    else:
        # A copy under the student's file name (error messages point at it), alone in its folder.
        copy = os.path.join(job_dir, "submission", os.path.basename(submission["path"]))
        os.makedirs(os.path.dirname(copy))
        shutil.copyfile(submission["path"], copy)
        submission_spec = dict(kind="file", path=copy)
    os.makedirs(os.path.join(job_dir, "home", "tmp"))
    job = dict(submission=submission_spec, checks=[dict(probe=p) for p in probes],
               memory_limit_bytes=int(memory_limit_gb * 2 ** 30), package_root=PACKAGE_ROOT)
    with open(os.path.join(job_dir, "job.json"), "w") as f:
        json.dump(job, f)
    isolation.prepare_job_dir(job_dir)
    return CasesFolder(job_dir)        # made after prepare_job_dir: it stays the grader's


def _as_dict(value):
    """``value`` if it is a dict, else an empty one (the child's messages are not trusted to be well formed)."""
    return value if isinstance(value, dict) else {}


def _read(job_dir, name):
    """``(meta, arrays)`` of a message from the child, or ``(None, error text)`` when it is unreadable."""
    try:
        return transport.read_message(job_dir, name)
    except transport.BadMessage as exc:
        return None, str(exc)


def _tamper_report(snapshot, watch):
    """What a child run changed outside its job folder: a list of sentences (empty when nothing)."""
    problems = []
    changed = snapshot.changed_files()
    if changed:
        backup_dir = snapshot.restore()
        names = ", ".join(os.path.relpath(p, os.path.dirname(PACKAGE_ROOT)) for p in changed[:3])
        print("spinup_lite.grade: warning: the grader's files changed while a submission ran: %s; they were "
              "restored (the changed versions are in %s)" % (", ".join(changed), backup_dir), file=sys.stderr)
        problems.append("the grader's files were changed while your code ran (%s); they have been restored" % names)
    if watch is not None:
        added, modified = watch.changes()
        if added:
            backup_dir = watch.move_away(added)
            problems.append("your code wrote importable files outside its temporary folder (%s); they were moved "
                            "to %s" % (", ".join(added[:3]), backup_dir))
        if modified:
            problems.append("modules or .pth files on the import path changed while your code ran (%s)"
                            % ", ".join(modified[:3]))
    return problems


def _run_all(isolation, job_dir, submission, make_cases, probes, time_limits, memory_limit_gb, startup_time_limit):
    cases_folder = _write_job(isolation, job_dir, submission, probes, memory_limit_gb)
    try:
        return _run_children(isolation, job_dir, cases_folder, make_cases, probes, time_limits, memory_limit_gb,
                             startup_time_limit)
    finally:
        cases_folder.close()


def _run_children(isolation, job_dir, cases_folder, make_cases, probes, time_limits, memory_limit_gb,
                  startup_time_limit):
    """Start children until every check has an outcome (a fresh child carries on after a timeout)."""
    outcomes = [None] * len(probes)
    attempts = {}          # index -> what the runner's audit hook refused during that check (and at load)
    pending = list(range(len(probes)))
    attempt = 0
    while pending:
        attempt += 1
        # Each child gets a fresh log and fresh markers, so a retry never sees the previous child's files.
        for name in os.listdir(job_dir):
            path = os.path.join(job_dir, name)
            if name.startswith("work_") and os.path.isdir(path):
                _remove_tree(path)
            elif name.startswith(("started_", runner.LOAD_MESSAGE + ".")):
                os.remove(path)
        log_path = os.path.join(job_dir, "child_%d.log" % attempt)
        snapshot = FileSnapshot(GRADER_ROOT)
        watch = None if isolation.isolated else ImportPathWatch()
        returncode, timed_out, startup_timeout = _run_child(isolation, job_dir, pending, time_limits,
                                                            startup_time_limit, log_path, cases_folder, make_cases)
        tampering = _tamper_report(snapshot, watch)

        if startup_timeout:
            message = ("loading your code took more than %g s (an endless loop at the top level of the file?)"
                       % startup_time_limit)
            for index in pending:
                outcomes[index] = Outcome("timeout", message)
            break
        load = None
        if transport.has_message(job_dir, runner.LOAD_MESSAGE):
            load, _ = _read(job_dir, runner.LOAD_MESSAGE)
        if load is None or not load.get("ok"):
            if load is None:
                message = "loading your code failed: " + _crash_message(returncode, log_path, memory_limit_gb)
            else:
                message = "loading your code failed: " + str(_as_dict(load.get("error")).get("text"))
            status = "tampered" if tampering or (load and load.get("guard")) else "load_error"
            if status == "tampered":
                message = "0 points: " + "; ".join(tampering + list((load or {}).get("guard") or [])) + "\n" + message
            for index in pending:
                outcomes[index] = Outcome(status, message)
            break
        load_attempts = [str(a) for a in load.get("guard") or []]

        finished = []
        for index in pending:
            if transport.has_message(job_dir, runner.result_message(index)):
                meta, arrays = _read(job_dir, runner.result_message(index))
                if meta is None:
                    outcomes[index] = Outcome("crash", "the grader could not read what your code returned: " + arrays)
                elif load_attempts or meta.get("guard"):
                    attempts[index] = load_attempts + [str(a) for a in meta.get("guard") or []]
                    outcomes[index] = Outcome("tampered", "0 points: " + "; ".join(attempts[index]))
                elif meta.get("ok"):
                    outcomes[index] = Outcome("ok", meta=_as_dict(meta.get("meta")), arrays=arrays)
                else:
                    outcomes[index] = _error_outcome(_as_dict(meta.get("error")), memory_limit_gb)
            elif transport.has_message(job_dir, runner.crash_message(index)):
                meta, _ = _read(job_dir, runner.crash_message(index))
                code = meta.get("returncode") if meta else None
                outcomes[index] = Outcome("crash", _crash_message(code if isinstance(code, int) else None,
                                                                  log_path, memory_limit_gb))
            else:
                break
            finished.append(index)
        rest = [i for i in pending if i not in finished]
        if rest:
            failed = rest[0]
            if timed_out == failed:
                outcomes[failed] = Outcome("timeout", "your code took longer than the %g s time limit of this "
                                           "check (an endless loop, or a very slow computation?)" % time_limits[failed])
            else:
                outcomes[failed] = Outcome("crash", _crash_message(returncode, log_path, memory_limit_gb))
            finished.append(failed)
        if tampering:
            for index in finished:
                outcomes[index] = Outcome("tampered", "0 points: " + "; ".join(tampering + attempts.get(index, [])))
        pending = rest[1:]
    return outcomes
