"""How the grader walls off the process that runs a submission: bubblewrap when it works, else a best-effort guard.

The grader never trusts the submission's process. What that process can reach depends on the mechanism that
:func:`choose` finds on this machine:

``"bwrap"`` (bubblewrap, Debian/Ubuntu package ``bubblewrap``)
    The checks run in a ``bwrap`` sandbox: the whole file system is mounted **read-only**, except the job's own
    temporary folder; ``/tmp``, ``/var/tmp``, ``/run`` and the home folders are replaced by empty private
    folders (what the interpreter needs from them is mounted back read-only); the sandbox has its own process
    ids (the grader's process, its terminal and its memory under ``/proc`` are out of sight), its own network
    (none), its own ``/dev`` and no controlling terminal. When the grader runs as root, the sandboxed
    interpreter also gives up root at once and continues as the user ``nobody``, so it cannot read files only
    root may read. Writing anywhere but the job folder fails with "read-only file system", whatever way the
    submission tries (Python, ctypes, a subprocess).

``"none"`` (no bubblewrap, or ``SPINUP_LITE_GRADE_ISOLATION=none``)
    The checks run in an ordinary child process, still with ``python -I`` (no current folder, no
    ``PYTHONPATH`` and no user site on the import path), a minimal environment and a fresh temporary working
    folder. The runner's audit hook (:class:`spinup_lite.grade.runner.WriteGuard`) refuses Python-level writes
    outside the job folder and reads of other processes under ``/proc``, and the grader compares the folders
    that can shadow its imports before and after each run (:class:`spinup_lite.grade.sandbox.ImportPathWatch`):
    new or changed modules and ``.pth`` files are moved away and the checks of that run get 0 points. Code
    that goes around Python (ctypes, a subprocess) is only caught afterwards, or not at all for reads; the
    grader prints a one-line notice that it runs in this mode.

``SPINUP_LITE_GRADE_ISOLATION`` (``auto``, the default; ``bwrap``: refuse to grade without it; ``none``) is for
whoever runs the grader; a submission cannot change the grader's environment.
"""
import functools
import os
import shutil
import subprocess
import sys
import tempfile

ENV_VAR = "SPINUP_LITE_GRADE_ISOLATION"
CHOICES = ("auto", "bwrap", "none")
NOBODY_UID = NOBODY_GID = 65534

# Folders replaced by an empty private one in the sandbox (what the interpreter needs from them is bound back).
HIDDEN_ROOTS = ("/tmp", "/var/tmp", "/run", "/root", "/home")

# The environment of the submission's process: these names only (the grader's own environment may hold
# credentials; a submission reads its own environment freely).
PASSED_ENV = ("PATH", "LANG", "LC_ALL", "LC_CTYPE", "TZ", "MUJOCO_GL", "PYOPENGL_PLATFORM", "LD_LIBRARY_PATH")

# What the sandboxed interpreter runs first: (as root in the sandbox) give up root, then import this very copy
# of spinup_lite from its folder, with no folder added to sys.path, and hand over to the runner.
# argv: PACKAGE_ROOT DROP_TO_UID(-1: keep) DROP_TO_GID RUNNER_ARGS...
BOOTSTRAP = """\
import os, sys
package_root, uid, gid = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
if uid >= 0:
    os.setgroups([])
    os.setgid(gid)
    os.setuid(uid)
import importlib.util
spec = importlib.util.spec_from_file_location(
    "spinup_lite", os.path.join(package_root, "__init__.py"), submodule_search_locations=[package_root])
module = importlib.util.module_from_spec(spec)
sys.modules["spinup_lite"] = module
spec.loader.exec_module(module)
if sys.argv[4:] == ["--probe"]:   # choose() checking that a sandboxed interpreter can read what it needs
    import numpy
    sys.exit(0)
from spinup_lite.grade import runner
status = runner.main(sys.argv[4:])
sys.stdout.flush()
sys.stderr.flush()
os._exit(status)   # every result is written: skip the interpreter's teardown (torch's takes a noticeable while)
"""


class Isolation:
    """The mechanism chosen for this machine, and how to start a child under it.

    Attributes:
        mechanism (str): ``"bwrap"`` or ``"none"``.
        reason (str): why there is no sandbox (empty for ``"bwrap"``).
        drop_to_nobody (bool): the sandboxed interpreter gives up root (the grader runs as root).
    """

    def __init__(self, mechanism, reason="", drop_to_nobody=False):
        self.mechanism, self.reason, self.drop_to_nobody = mechanism, reason, drop_to_nobody

    @property
    def isolated(self):
        return self.mechanism == "bwrap"

    def notice(self):
        """The one line the grader prints when it cannot isolate submissions (None when it can)."""
        if self.isolated:
            return None
        return ("spinup_lite.grade: notice: submissions are not isolated (%s); the checks run with the best-effort "
                "guard only. To isolate them, install bubblewrap (Debian/Ubuntu: apt-get install bubblewrap)."
                % self.reason)

    def prepare_job_dir(self, job_dir):
        """Give the job folder to the user the sandbox runs as (it writes results, markers and work folders)."""
        if self.drop_to_nobody:
            for folder, _, names in os.walk(job_dir):
                for path in [folder] + [os.path.join(folder, n) for n in names]:
                    os.chown(path, NOBODY_UID, NOBODY_GID)

    def command(self, package_root, job_dir, runner_args, read_only=()):
        """The argv that runs ``spinup_lite.grade.runner`` with ``runner_args`` on the job in ``job_dir``.

        ``read_only``: folders inside ``job_dir`` that the sandboxed process may read but not change (in the
        sandbox they are read-only mounts, which can be neither written into, nor renamed, nor removed).
        """
        uid, gid = (NOBODY_UID, NOBODY_GID) if self.drop_to_nobody else (-1, -1)
        python = [sys.executable, "-I", "-B", "-u", "-c", BOOTSTRAP, package_root, str(uid), str(gid)]
        python += list(runner_args)
        if not self.isolated:
            return python
        return bwrap_arguments(package_root, job_dir, self.drop_to_nobody, read_only) + ["--"] + python

    def env(self, job_dir):
        """The child's environment: a few harmless variables, one thread, and HOME/TMPDIR in the job folder."""
        env = {name: os.environ[name] for name in PASSED_ENV if name in os.environ}
        env.setdefault("PATH", "/usr/bin:/bin")
        home = os.path.join(job_dir, "home")
        # One thread each: the child shares the machine's cores, and fewer threads need less address space.
        env.update(OMP_NUM_THREADS="1", MKL_NUM_THREADS="1", HOME=home, TMPDIR=os.path.join(home, "tmp"),
                   XDG_CACHE_HOME=os.path.join(home, ".cache"), MPLCONFIGDIR=os.path.join(home, ".matplotlib"))
        return env


def _under(path, root):
    return path == root or path.startswith(root.rstrip(os.sep) + os.sep)


def paths_the_interpreter_needs(package_root):
    """Folders the sandboxed interpreter reads: its prefixes, the package and every folder on the import path."""
    wanted = {sys.prefix, sys.base_prefix, sys.exec_prefix, sys.base_exec_prefix,
              os.path.dirname(os.path.realpath(sys.executable)), os.path.dirname(os.path.abspath(sys.executable)),
              package_root}
    start = os.path.realpath(os.getcwd())
    wanted.update(p for p in sys.path if p and os.path.isdir(p) and os.path.realpath(p) != start)
    found = set()
    for path in wanted:
        for variant in (os.path.abspath(path), os.path.realpath(path)):
            if os.path.isdir(variant):
                found.add(variant)
    # A folder inside another one on the list is bound with it.
    return sorted(p for p in found if not any(q != p and _under(p, q) for q in found))


def bwrap_arguments(package_root, job_dir, drop_to_nobody, read_only=()):
    """bubblewrap's arguments (up to the command) for a sandbox whose only writable folder is ``job_dir``
    (less the folders in ``read_only``, which must lie inside it)."""
    args = ["bwrap", "--ro-bind", "/", "/", "--dev", "/dev", "--proc", "/proc"]
    for root in HIDDEN_ROOTS:
        if os.path.isdir(root) and not os.path.islink(root):
            args += ["--perms", "0755", "--tmpfs", root]     # (traversable: things are bound back inside)
    made = set()

    def traversable_parents(path):
        """``--dir`` for the folders between a hidden root and ``path`` (bwrap would make them 0700)."""
        root = next((r for r in HIDDEN_ROOTS if _under(path, r)), None)
        ancestors, parent = [], os.path.dirname(path)
        while root is not None and parent != root and _under(parent, root):
            ancestors.append(parent)
            parent = os.path.dirname(parent)
        extra = []
        for folder in reversed(ancestors):
            if folder not in made:
                made.add(folder)
                extra += ["--perms", "0755", "--dir", folder]
        return extra

    for path in paths_the_interpreter_needs(package_root):
        if any(_under(path, root) for root in HIDDEN_ROOTS):
            args += traversable_parents(path) + ["--ro-bind", path, path]
    job_dir = os.path.realpath(job_dir)
    args += traversable_parents(job_dir)
    args += ["--bind", job_dir, job_dir]
    for folder in read_only:
        folder = os.path.realpath(folder)
        if not _under(folder, job_dir) or folder == job_dir:
            raise ValueError("%s is not a folder inside the job folder %s" % (folder, job_dir))
        args += ["--ro-bind", folder, folder]
    args += ["--chdir", job_dir, "--die-with-parent", "--new-session"]
    if drop_to_nobody:
        # Root without a user namespace, so that the interpreter can switch to the real user nobody (a user
        # namespace would map the sandbox's users back onto root). bwrap drops every other capability and sets
        # no_new_privs, so nothing can win root back.
        args += ["--unshare-pid", "--unshare-net", "--unshare-ipc", "--unshare-uts", "--unshare-cgroup-try",
                 "--cap-add", "CAP_SETUID", "--cap-add", "CAP_SETGID"]
    else:
        args += ["--unshare-all"]
    return args


@functools.lru_cache(maxsize=None)
def _probe(package_root, drop_to_nobody):
    """None if a sandboxed interpreter can start here and import the runner, else what went wrong."""
    if shutil.which("bwrap") is None:
        return "bubblewrap (bwrap) is not installed"
    job_dir = tempfile.mkdtemp(prefix="spinup_lite_grade_probe_")
    try:
        isolation = Isolation("bwrap", drop_to_nobody=drop_to_nobody)
        isolation.prepare_job_dir(job_dir)
        result = subprocess.run(isolation.command(package_root, job_dir, ["--probe"]), env=isolation.env(job_dir),
                                stdin=subprocess.DEVNULL, capture_output=True, timeout=60)
    except (OSError, subprocess.SubprocessError) as exc:
        return "bwrap could not start: %s" % exc
    finally:
        shutil.rmtree(job_dir, ignore_errors=True)
    if result.returncode != 0:
        last = (result.stderr or result.stdout).decode(errors="replace").strip().splitlines()
        return "bwrap does not work here: %s" % (last[-1] if last else "exit status %d" % result.returncode)
    return None


def choose(package_root):
    """The :class:`Isolation` to use now (``SPINUP_LITE_GRADE_ISOLATION`` decides between auto, bwrap, none).

    Raises:
        UserError: ``SPINUP_LITE_GRADE_ISOLATION`` has an unknown value, or is ``bwrap`` and bwrap does not work.
    """
    from spinup_lite.utils.errors import UserError

    wanted = os.environ.get(ENV_VAR, "auto").strip().lower() or "auto"
    if wanted not in CHOICES:
        raise UserError("%s=%s is not one of %s" % (ENV_VAR, wanted, ", ".join(CHOICES)))
    if wanted == "none":
        return Isolation("none", "%s=none" % ENV_VAR)
    # As root, first try giving up root inside the sandbox; that fails where the user nobody cannot read the
    # interpreter (e.g. a Python installed under /root), and then the sandbox runs as it is.
    problems = []
    for drop_to_nobody in ((True, False) if os.geteuid() == 0 else (False,)):
        problem = _probe(package_root, drop_to_nobody)
        if problem is None:
            return Isolation("bwrap", drop_to_nobody=drop_to_nobody)
        problems.append(problem)
        if shutil.which("bwrap") is None:
            break
    problem = problems[0]
    if wanted == "bwrap":
        raise UserError("%s=bwrap, but %s; install bubblewrap (apt-get install bubblewrap) or let the grader "
                        "fall back with %s=auto" % (ENV_VAR, problem, ENV_VAR))
    return Isolation("none", problem)
