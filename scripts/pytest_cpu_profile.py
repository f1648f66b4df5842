"""A pytest plugin that writes, per test, its wall time and its CPU time: this process's and that of the
subprocesses it waited for (interpreter starts, training runs, Sphinx builds). CPU time barely changes with
the machine's load, where wall time does; the two columns together say where a test's time goes.

    PYTHONPATH=$PWD:$PWD/scripts python -m pytest tests -n 2 --dist worksteal -p no:cacheprovider \\
        -p pytest_cpu_profile
    sort -t$'\\t' -k3 -rn /tmp/pytest_cpu_*.tsv | head      # or any table tool

One file per xdist worker, ``$PYTEST_CPU_PROFILE_OUT_<worker>.tsv`` (default prefix ``/tmp/pytest_cpu``),
appended to; lines ``nodeid, wall s, own CPU s, children's CPU s, load average``. Not counted: processes
that nobody waits for, such as the grader's sandboxed interpreter under bubblewrap (its CPU shows with
SPINUP_LITE_GRADE_ISOLATION=none).
"""
import os
import resource
import time

import pytest


def _cpu(who):
    usage = resource.getrusage(who)
    return usage.ru_utime + usage.ru_stime


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    start, own, children = time.time(), _cpu(resource.RUSAGE_SELF), _cpu(resource.RUSAGE_CHILDREN)
    yield
    wall = time.time() - start
    own, children = _cpu(resource.RUSAGE_SELF) - own, _cpu(resource.RUSAGE_CHILDREN) - children
    prefix = os.environ.get("PYTEST_CPU_PROFILE_OUT", "/tmp/pytest_cpu")
    with open("%s_%s.tsv" % (prefix, os.environ.get("PYTEST_XDIST_WORKER", "main")), "a") as f:
        f.write("%s\t%.3f\t%.3f\t%.3f\t%.2f\n" % (item.nodeid, wall, own, children, os.getloadavg()[0]))
