"""Re-launching the current command as N processes linked by torch.distributed: :func:`fork`.

It is :func:`spinup_lite.utils.parallel.fork` (see that module for the rest of the parallel helpers), kept
apart because it needs no torch: the process that calls it only starts the copies and waits for them, so
with nothing else to do it need not spend seconds importing torch (``run_entrypoint`` with ``--num_cpu N``).
"""
import contextlib
import os
import socket
import subprocess
import sys
import time

from spinup_lite.utils import interrupts


def _free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def fork(n, hold_sigint=False):
    """Re-launch the current command as ``n`` processes linked by torch.distributed, then exit.

    Does nothing when ``n <= 1`` or when this process already belongs to a group (it was started by
    ``fork`` itself or by ``torchrun``). Otherwise the parent starts ``n`` copies of ``sys.argv`` with the
    rendezvous variables set, waits for all of them, and exits with the exit code of the first process to
    fail (after stopping the others), or 0.

    Args:
        n (int): number of processes.
        hold_sigint (bool): start the copies with SIGINT blocked, so that a Ctrl-C during their start-up
            waits for them to set up their own handler; only for a command that does so first thing
            (``run_entrypoint`` does, see :mod:`spinup_lite.utils.interrupts`), or Ctrl-C would never reach it.
    """
    if n <= 1 or "WORLD_SIZE" in os.environ:
        return
    env = dict(os.environ, MASTER_ADDR="127.0.0.1", MASTER_PORT=str(_free_port()), WORLD_SIZE=str(n))
    # Each process gets its share of the cores; more threads than cores only makes them fight.
    threads = max(1, (os.cpu_count() or 1) // n)
    env.setdefault("OMP_NUM_THREADS", str(threads))
    children = []
    for rank in range(n):
        child_env = dict(env, RANK=str(rank), LOCAL_RANK=str(rank))
        with interrupts.sigint_blocked() if hold_sigint else contextlib.nullcontext():
            children.append(subprocess.Popen([sys.executable] + sys.argv, env=child_env))
    status = 0
    try:
        running = list(children)
        while running:
            for child in list(running):
                code = child.poll()
                if code is None:
                    continue
                running.remove(child)
                if code != 0 and status == 0:
                    # The first rank to fail decides the exit status; the others would wait for it
                    # forever (or fail with a less useful error), so stop them.
                    status = code
                    for other in running:
                        other.terminate()
            time.sleep(0.05)
    except KeyboardInterrupt:
        for child in children:
            child.terminate()
        status = 130
    sys.exit(status)
