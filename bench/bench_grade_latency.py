"""How long the autograder takes to answer, from the command line, as a student sees it.

What is measured: the wall-clock time of ``python -m spinup_lite.grade FILE`` from start to exit (interpreter
start, the grader's imports, the sandboxed interpreter, every check, the report), and the CPU time of the
grader's own process (what ``getrusage`` reports for the command; the sandboxed interpreter's CPU is not in it,
since its processes are killed with their group rather than waited for), ``--repeats`` times each,
interleaved (one round of every case, then the next round), so that a change in the machine's load hits every
case alike. The median and the range are printed. The cases:

* ``1.1``: the reference solution of exercise 1.1 (every check);
* ``1.3``: the reference solution of exercise 1.3 (every check: exercise 1.3 has no training check);
* ``1.2-quick``: the reference solution of exercise 1.2 with ``--skip-training``;
* ``usage:*``: three usage errors (a missing file, an unknown exercise, an empty file), which must answer with
  one line before any heavy import.

Run it on a quiet machine, from the repository root::

    PYTHONPATH=$PWD python bench/bench_grade_latency.py --repeats 5

To compare two checkouts back to back (say main and a branch), name them with ``--root``; each round then runs
every case in each checkout in turn (with that checkout on ``PYTHONPATH``)::

    python bench/bench_grade_latency.py --repeats 5 --root /path/to/main --root .

The README's stated latencies come from this script. It asserts nothing about speed (speed goals live here,
not in the unit tests); it fails only if a grade does not come back as expected (full marks, or exit 2 with
one line for a usage error).
"""
import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def cases(scratch, root):
    empty = os.path.join(scratch, "exercise1_1.py")
    open(empty, "w").close()
    unknown = os.path.join(scratch, "answer.py")
    with open(unknown, "w") as f:
        f.write('EXERCISE = "9.9"\n')
    solutions = os.path.join(root, "solutions", "problem_set_1")
    return [
        ("1.1", [os.path.join(solutions, "exercise1_1.py")], 0),
        ("1.3", [os.path.join(solutions, "exercise1_3.py")], 0),
        # exit 1: with the training check skipped the score is not final, so not "full marks"
        ("1.2-quick", [os.path.join(solutions, "exercise1_2.py"), "--skip-training"], 1),
        ("usage:missing file", [os.path.join(scratch, "no_such_exercise1_1.py")], 2),
        ("usage:unknown exercise", [unknown], 2),
        ("usage:empty file", [empty], 2),
    ]


def run_once(root, args, expected_code):
    """``(wall seconds, CPU seconds, problem)``: problem is None when the grader answered as expected, else what
    went wrong. The CPU time is the grader process's (and any child it waited for), not the sandbox's."""
    env = dict(os.environ, PYTHONPATH=root)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    result = subprocess.run([sys.executable, "-m", "spinup_lite.grade"] + args, capture_output=True, text=True,
                            cwd=root, env=env)
    elapsed = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    problem = None
    if result.returncode != expected_code:
        problem = "exited %d, expected %d: %s" % (result.returncode, expected_code,
                                                  (result.stderr or result.stdout).strip()[-300:])
    elif expected_code == 2 and len(result.stderr.strip().splitlines()) != 1:
        problem = "a usage error printed more than one line: " + result.stderr
    return elapsed, cpu, problem


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--only", nargs="*", help="names of the cases to run (default: all)")
    parser.add_argument("--root", action="append", help="a checkout to grade with (repeatable; default: this one)")
    args = parser.parse_args()
    roots = [os.path.abspath(r) for r in (args.root or [ROOT])]
    with tempfile.TemporaryDirectory() as scratch:
        chosen = [(root, name, grade_args, code) for root in roots for name, grade_args, code in cases(scratch, root)
                  if not args.only or name in args.only]
        times = {(root, name): [] for root, name, _, _ in chosen}
        cpu_times = {key: [] for key in times}
        problems = {}
        load_before = os.getloadavg()[0]
        for _ in range(args.repeats):
            for name in dict.fromkeys(name for _, name, _, _ in chosen):     # each case in every checkout in turn
                for root, _, grade_args, code in [c for c in chosen if c[1] == name]:
                    elapsed, cpu, problem = run_once(root, grade_args, code)
                    times[root, name].append(elapsed)
                    cpu_times[root, name].append(cpu)
                    if problem:
                        problems[root, name] = problem
    print("load average (1 min): %.1f before, %.1f after" % (load_before, os.getloadavg()[0]))
    print("%-24s %8s %8s %8s %9s  %s" % ("case", "median", "min", "max", "CPU med.", "checkout"))
    for (root, name), values in times.items():
        print("%-24s %7.2fs %7.2fs %7.2fs %8.2fs  %s%s" % (
            name, statistics.median(values), min(values), max(values), statistics.median(cpu_times[root, name]),
            root, "  (NOT AS EXPECTED)" if (root, name) in problems else ""))
    for (root, name), problem in problems.items():
        print("%s in %s: %s" % (name, root, problem), file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
