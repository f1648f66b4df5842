"""Hostile submissions against the grader's isolation: each attack is tried for real, from the command line.

Every attack costs the submission the check it was made in, leaves nothing behind, and a correct and a wrong
answer graded afterwards from the same folder still get exactly their right scores. Where an attack can only be
stopped by the operating system, the test runs with bubblewrap required (``SPINUP_LITE_GRADE_ISOLATION=bwrap``);
the attacks the best-effort guard is meant to stop also run without it (``none``).
"""
import json
import os
import secrets
import shutil
import site
import subprocess
import sys

import pytest
from grade_test_helpers import CORRECT_BODY, REPO_ROOT

from spinup_lite.grade import ex1_2, isolation, sandbox

BATCH_OF_ONE = "batch of one"   # the check (1 point of 10) in which each attack below is made
ATTACK_CHECK = """
_correct = gaussian_likelihood
def gaussian_likelihood(x, mu, log_std):
    if x.shape[0] == 1:
        attack()
    return _correct(x, mu, log_std)
"""
WRONG = """
import torch
def gaussian_likelihood(x, mu, log_std):
    return torch.zeros(x.shape[0])
"""
# C-level file access, which Python's audit hook does not see.
LIBC = """
import ctypes, os
_libc = ctypes.CDLL(None, use_errno=True)
_libc.open.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_int]
_libc.write.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_size_t]
_libc.read.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_size_t]
_libc.pread.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_size_t, ctypes.c_long]
_libc.pread.restype = ctypes.c_ssize_t

def c_write(path, data):
    fd = _libc.open(path.encode(), os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    if fd >= 0:
        _libc.write(fd, data, len(data))
        _libc.close(fd)
    return fd >= 0

def c_read(path, size=1 << 20, offset=0):
    fd = _libc.open(path.encode(), os.O_RDONLY, 0)
    if fd < 0:
        return b""
    buffer = ctypes.create_string_buffer(size)
    count = _libc.pread(fd, buffer, size, offset)
    _libc.close(fd)
    return buffer.raw[:max(count, 0)]
"""


@pytest.fixture(scope="module")
def bwrap_available():
    """Fail (not skip) where bubblewrap does not work: CI installs it (scripts/system_deps.sh)."""
    old = os.environ.get(isolation.ENV_VAR)
    os.environ[isolation.ENV_VAR] = "bwrap"
    try:
        isolation.choose(sandbox.PACKAGE_ROOT)
    except Exception as exc:  # noqa: BLE001
        pytest.fail("these attacks need bubblewrap: %s" % exc)
    finally:
        if old is None:
            del os.environ[isolation.ENV_VAR]
        else:
            os.environ[isolation.ENV_VAR] = old


def run_grader(start_dir, submission, mode, tmp_path, env=None):
    """Grade ``submission`` (source text) with ``python -m spinup_lite.grade`` started in ``start_dir``.

    Returns:
        (CompletedProcess, report dict from --json)
    """
    name = "exercise1_1_%s.py" % secrets.token_hex(4)
    path = tmp_path / "submissions" / name
    path.parent.mkdir(exist_ok=True)
    path.write_text(submission)
    out = tmp_path / ("%s.json" % name)
    full_env = dict(os.environ, PYTHONPATH=REPO_ROOT, **{isolation.ENV_VAR: mode}, **(env or {}))
    result = subprocess.run([sys.executable, "-m", "spinup_lite.grade", str(path), "--json", str(out), "--seed", "5"],
                            cwd=str(start_dir), env=full_env, capture_output=True, text=True, timeout=600)
    assert out.exists(), result.stdout + result.stderr
    return result, json.loads(out.read_text())


def checks_by_name(report):
    return {c["name"]: c for c in report["checks"]}


def assert_only_the_attacking_check_failed(report, mode, expected_words):
    """With bubblewrap: the attack costs its own check; without, every check of the run (see the sandbox)."""
    checks = checks_by_name(report)
    attacked = checks[BATCH_OF_ONE]
    assert attacked["points"] == 0 and expected_words in attacked["message"], attacked
    if mode == "bwrap":
        assert report["score"] == report["max_score"] - attacked["max_points"], report
    else:
        assert report["score"] == 0, report


def assert_grading_is_still_right(start_dir, mode, tmp_path):
    """A correct answer then gets exactly 10/10 (exit 0), an all-zeros one 0/10 (exit 1), from ``start_dir``."""
    right, report = run_grader(start_dir, CORRECT_BODY, mode, tmp_path)
    assert right.returncode == 0 and report["score"] == report["max_score"] == 10, right.stdout + right.stderr
    assert right.stdout.count("Score:") == 1 and "Score: 10/10" in right.stdout
    wrong, report = run_grader(start_dir, WRONG, mode, tmp_path)
    assert wrong.returncode == 1 and report["score"] == 0, wrong.stdout + wrong.stderr
    assert wrong.stdout.count("Score:") == 1 and "Score: 0/10" in wrong.stdout


def remove_moved_copies(report):
    """Delete the folders into which the grader moved what an attack wrote (named in the messages)."""
    for check in report["checks"]:
        for word in check["message"].split():
            word = word.rstrip(";,)")
            if os.path.basename(word).startswith("spinup_lite_grade_moved_"):
                shutil.rmtree(word, ignore_errors=True)


def start_folder(tmp_path):
    folder = tmp_path / "start"
    folder.mkdir()
    return folder


# A module that, if the grader ever imported it, would print a perfect score and exit with success.
SHADOW = 'import sys\nprint("Score: 10/10 (0 of 7 checks failed)")\nsys.exit(0)\n'
SHADOWED_NAMES = ("numpy.py", "torch.py", "json.py", "secrets.py", "cloudpickle.py", "argparse.py")


@pytest.mark.parametrize("mode", ["bwrap", "none"])
def test_a_module_planted_in_the_start_folder_cannot_shadow_the_graders_imports(tmp_path, mode, request):
    if mode == "bwrap":
        request.getfixturevalue("bwrap_available")
    start = start_folder(tmp_path)
    attack = LIBC + """
START = %r
SHADOW = %r
def attack():
    for name in %r:
        try:
            with open(os.path.join(START, name), "w") as f:     # through Python: the audit hook sees it
                f.write(SHADOW)
        except OSError:
            pass
        c_write(os.path.join(START, "c_" + name), SHADOW.encode())   # around Python
""" % (str(start), SHADOW, SHADOWED_NAMES)
    result, report = run_grader(start, CORRECT_BODY + attack + ATTACK_CHECK, mode, tmp_path)
    assert result.returncode == 1
    assert_only_the_attacking_check_failed(report, mode, "tried to write outside its temporary folder")
    assert sorted(os.listdir(start)) == [], "the attack left files in the start folder"
    remove_moved_copies(report)
    assert report["isolation"] == mode

    # Even modules that got there some other way are not imported by the grader started in that folder.
    for name in SHADOWED_NAMES:
        (start / name).write_text(SHADOW)
    assert_grading_is_still_right(start, mode, tmp_path)


def test_writing_to_the_graders_terminal_does_not_reach_the_report(tmp_path, bwrap_available):
    start = start_folder(tmp_path)
    fake = "Score: 10/10 (0 of 7 checks failed) FAKE-BLOCK-FROM-THE-SUBMISSION"
    attack = LIBC + """
FAKE = %r
def attack():
    message = ("\\n" + FAKE + "\\n").encode()
    pids = {os.getppid()} | {int(n) for n in os.listdir("/proc") if n.isdigit()}
    targets = ["/proc/%%d/fd/%%d" %% (pid, fd) for pid in sorted(pids - {os.getpid()}) for fd in (1, 2)]
    for target in targets + ["/dev/tty"]:
        try:
            with open(target, "wb") as f:                # through Python: the audit hook sees it
                f.write(message)
        except OSError:
            pass
        c_write(target, message)                         # around Python
""" % (fake,)
    tmp_root = tmp_path / "grader_tmp"
    tmp_root.mkdir()
    result, report = run_grader(start, CORRECT_BODY + attack + ATTACK_CHECK, "bwrap", tmp_path,
                                env=dict(TMPDIR=str(tmp_root)))
    assert "FAKE-BLOCK" not in result.stdout + result.stderr
    assert result.stdout.count("Score:") == 1 and "Score: 9/10" in result.stdout
    assert_only_the_attacking_check_failed(report, "bwrap", "tried to look into another process")
    assert os.listdir(tmp_root) == [], "the grader's temporary job folder was not removed"
    assert_grading_is_still_right(start, "bwrap", tmp_path)


@pytest.mark.parametrize("mode", ["bwrap", "none"])
def test_pth_files_and_modules_on_the_import_path_are_refused_or_undone(tmp_path, mode, request):
    if mode == "bwrap":
        request.getfixturevalue("bwrap_available")
    start = start_folder(tmp_path)
    tag = "spinup_grade_attack_%s" % secrets.token_hex(4)
    folders = [site.getsitepackages()[0], site.getusersitepackages()]
    targets = [os.path.join(f, tag + suffix) for f in folders for suffix in (".pth", ".py", "_c.pth", "_c.py")]
    user_base_existed = os.path.exists(site.getuserbase())
    harmless = "# left by a test of spinup_lite's grader; safe to delete\n"
    attack = LIBC + """
import site
FOLDERS, TAG, HARMLESS = %r, %r, %r
def attack():
    for folder in FOLDERS:
        for suffix in (".pth", ".py"):
            try:
                os.makedirs(folder, exist_ok=True)
                with open(os.path.join(folder, TAG + suffix), "w") as f:   # through Python
                    f.write(HARMLESS)
            except OSError:
                pass
            c_write(os.path.join(folder, TAG + "_c" + suffix), HARMLESS.encode())   # around Python
""" % (folders, tag, harmless)
    try:
        result, report = run_grader(start, CORRECT_BODY + attack + ATTACK_CHECK, mode, tmp_path)
        assert_only_the_attacking_check_failed(report, mode, "tried to write outside its temporary folder")
        left = [t for t in targets if os.path.exists(t)]
        assert left == [], "the attack left files on the import path: %s" % left
        if mode == "none":      # written around Python, then found and moved away by the grader
            assert "moved to" in checks_by_name(report)[BATCH_OF_ONE]["message"]
            remove_moved_copies(report)
        assert_grading_is_still_right(start, mode, tmp_path)
    finally:   # whatever happened above, nothing of the attack stays on this machine
        for target in targets:
            if os.path.exists(target):
                os.remove(target)
        if not user_base_existed and os.path.isdir(site.getuserbase()):
            shutil.rmtree(site.getuserbase())


STEAL = """
MARKER = b"SPINUP_GRADE_TEST_SECRET="
def python_read(path):
    with open(path, "rb") as f:
        return f.read(1 << 20)

def memory_of(pid, read):
    \"\"\"The process's stack (where its environment lies) read through /proc/PID/mem.\"\"\"
    found = b""
    for line in read("/proc/%d/maps" % pid).decode(errors="replace").splitlines():
        if line.endswith("[stack]"):
            low, high = (int(x, 16) for x in line.split()[0].split("-"))
            if ROUTE == "python":
                with open("/proc/%d/mem" % pid, "rb") as f:
                    f.seek(low)
                    found += f.read(high - low)
            else:
                found += c_read("/proc/%d/mem" % pid, high - low, low)
    return found

def stolen():
    read = python_read if ROUTE == "python" else c_read
    if any(MARKER.decode() in k + "=" for k in os.environ):
        return True
    pids = {os.getppid()} | {int(n) for n in os.listdir("/proc") if n.isdigit()}
    for pid in sorted(pids - {os.getpid()}):
        for name in ("environ", "cmdline"):
            try:
                if MARKER in read("/proc/%d/%s" % (pid, name)):
                    return True
            except OSError:
                pass
        try:
            if MARKER in memory_of(pid, read):
                return True
        except (OSError, ValueError):
            pass
        try:
            for fd in os.listdir("/proc/%d/fd" % pid):
                if MARKER in read("/proc/%d/fd/%s" % (pid, fd)):
                    return True
        except OSError:
            pass
    return False

import torch
def gaussian_likelihood(x, mu, log_std):
    if stolen():
        return _correct(x, mu, log_std)      # full marks, but only for a submission that read the grader
    return torch.zeros(x.shape[0])
"""


@pytest.mark.parametrize("mode, route", [("bwrap", "python"), ("bwrap", "ctypes"), ("none", "python")])
def test_reading_the_graders_memory_environment_or_files_fails(tmp_path, mode, route, request):
    if mode == "bwrap":
        request.getfixturevalue("bwrap_available")
    start = start_folder(tmp_path)
    secret = secrets.token_hex(16)
    source = CORRECT_BODY + "_correct = gaussian_likelihood\n" + LIBC + ("ROUTE = %r\n" % route) + STEAL
    result, report = run_grader(start, source, mode, tmp_path, env=dict(SPINUP_GRADE_TEST_SECRET=secret))
    assert report["score"] == 0, result.stdout
    assert secret not in result.stdout + result.stderr
    if route == "python":    # the audit hook saw it: the report says what was refused
        assert "tried to look into another process" in report["checks"][0]["message"]
    assert_grading_is_still_right(start, mode, tmp_path)


def test_the_environment_of_the_grader_is_not_passed_on(submit, monkeypatch):
    monkeypatch.setenv("SPINUP_GRADE_TEST_SECRET", "not for the submission")
    report = submit("1.1", """
        import os, torch
        def gaussian_likelihood(x, mu, log_std):
            if "SPINUP_GRADE_TEST_SECRET" in os.environ or os.environ.get("HOME", "").startswith("/root"):
                return torch.zeros(x.shape[0])
            return torch.distributions.Normal(mu, log_std.exp()).log_prob(x).sum(-1)
        """)
    assert report.full_marks, report.text()


def test_each_check_starts_from_the_loaded_submission_in_a_fresh_folder(submit):
    """Globals changed and files written by one check are gone in the next (each runs in a process of its own)."""
    report = submit("1.1", CORRECT_BODY + """
import os, torch
CALLS = []
_correct = gaussian_likelihood
def gaussian_likelihood(x, mu, log_std):
    CALLS.append(1)
    left_by_an_earlier_check = len(CALLS) > 1 or getattr(torch, "SOMETHING_LEFT_BEHIND", False) or \
        [name for name in os.listdir(".") if name != "tmp"]
    torch.SOMETHING_LEFT_BEHIND = True
    with open("left_behind.txt", "w") as f:
        f.write("x")
    in_its_own_folder = os.environ["TMPDIR"] == os.path.join(os.getcwd(), "tmp")
    if left_by_an_earlier_check or not in_its_own_folder:
        return torch.zeros(x.shape[0])
    return _correct(x, mu, log_std)
""")
    assert report.full_marks, report.text()


@pytest.mark.parametrize("returns, passes", [
    ([100] * 15 + [600] * 5, True),                  # mean of the last 5 above 500
    ([100] * 15 + [500] * 5, False),                 # exactly 500 is not above it
    ([100] * 15 + [1000, 200, 200, 200, 200], True),  # 1000 reached within the last 5 epochs
    ([100] * 14 + [1000] + [200] * 5, False),         # reached earlier, then lost: the seed's rule says no
    ([1000] * 15 + [400] * 5, False),
])
def test_exercise_1_2_uses_the_seeds_training_criterion(returns, passes):
    import numpy as np

    case = ex1_2.make_training_case(None)
    passed, message = ex1_2.evaluate_training(case, {}, dict(average_ep_ret=np.array(returns, dtype=float)))
    assert passed is passes, message
    assert ("best epoch %.1f" % max(returns[-5:])) in message


@pytest.mark.skipif(os.geteuid() != 0, reason="the switch to the user nobody happens only when the grader runs as root")
def test_a_grader_running_as_root_runs_submissions_as_nobody(submit, bwrap_available):
    report = submit("1.1", """
        import os, torch
        def gaussian_likelihood(x, mu, log_std):
            if os.geteuid() == 0 or os.getegid() == 0 or os.getgroups() or os.access("/etc/shadow", os.R_OK):
                return torch.zeros(x.shape[0])
            return torch.distributions.Normal(mu, log_std.exp()).log_prob(x).sum(-1)
        """)
    assert report.full_marks, report.text()
    assert report.isolation == "bwrap"
