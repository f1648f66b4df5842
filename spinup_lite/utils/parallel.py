"""Parallel training on one machine (or several) with ``torch.distributed``, in place of MPI.

The on-policy algorithms split each epoch's environment steps over N processes. Every process runs the
same code on its own copy of the environment, the parameters start identical (:func:`sync_params`),
and after each backward pass the gradients are averaged (:func:`avg_grads`), so all copies take the same
optimizer step and stay identical. Statistics for the log are computed over the values of all processes
(:func:`statistics_scalar`).

Two ways to start the processes:

* ``fork(n)`` (what ``--cpu N`` does): re-launches the current command as N local processes and waits.
* ``torchrun --nproc_per_node N script.py`` (or with ``--nnodes``/``--rdzv-endpoint`` over several
  machines): torchrun sets ``RANK``/``WORLD_SIZE``/``MASTER_ADDR``/``MASTER_PORT`` itself, and ``fork``
  then does nothing. Only the gloo backend is used, so no MPI or GPU is needed.

With one process, every function here is a cheap no-op or the identity, so algorithms call them
unconditionally.
"""
import os

import numpy as np
import torch
import torch.distributed as dist

# fork lives in a module of its own, which imports no torch: the process that only starts the copies and
# waits for them (run_entrypoint's, for --num_cpu N) then skips torch's import, seconds of CPU and hundreds
# of MB. It stays part of this module's interface: parallel.fork.
from spinup_lite.utils.relaunch import fork  # noqa: F401


def _in_group():
    return dist.is_available() and dist.is_initialized()


def proc_id():
    """Rank of the calling process (0 when not running in parallel)."""
    if _in_group():
        return dist.get_rank()
    return int(os.environ.get("RANK", 0))


def num_procs():
    """Number of processes training together (1 when not running in parallel)."""
    if _in_group():
        return dist.get_world_size()
    return int(os.environ.get("WORLD_SIZE", 1))


def setup_pytorch_for_parallel():
    """Join the process group (when there are several processes) and share the CPU threads fairly.

    Call once at the start of every training function.
    """
    world_size = int(os.environ.get("WORLD_SIZE", 1))
    if world_size > 1 and not _in_group():
        dist.init_process_group(backend="gloo", rank=int(os.environ["RANK"]), world_size=world_size)
    if num_procs() > 1:
        torch.set_num_threads(max(1, (os.cpu_count() or 1) // num_procs()))


def leave_group():
    """Leave the process group once this process's share of the work is done (no-op for one process).

    Every on-policy training function calls it before returning. A process that exits while gloo's threads
    are still running now and then aborts after its work is done ("terminate called without an active
    exception", exit status 250), which would make a finished parallel run look failed. Not called on the
    way out of an error, so a failing rank still fails the whole group as before.
    """
    if dist.is_initialized():
        dist.destroy_process_group()


def _allreduce(x, op):
    """All-reduce a number or array over processes; returns the same kind (scalar stays scalar)."""
    scalar = np.isscalar(x)
    buf = torch.as_tensor(np.asarray(x, dtype=np.float64)).clone()
    if num_procs() > 1:
        dist.all_reduce(buf, op=op)
    out = buf.numpy()
    return out.item() if scalar else out


def sum_all(x):
    """Sum a scalar or array over all processes."""
    return _allreduce(x, dist.ReduceOp.SUM)


def avg(x):
    """Average a scalar or array over all processes (the seed's ``mpi_avg``)."""
    return sum_all(x) / num_procs()


def broadcast(x, root=0):
    """Send a numpy array from ``root`` to all processes, in place; returns it."""
    if num_procs() > 1:
        buf = torch.as_tensor(x)
        dist.broadcast(buf, src=root)
        x[...] = buf.numpy()
    return x


def statistics_scalar(x, with_min_and_max=False):
    """Mean and standard deviation (and optionally min and max) of ``x`` over all processes.

    Args:
        x: array-like of samples of a scalar quantity; processes may hold different numbers of samples.
        with_min_and_max (bool): also return the minimum and maximum.

    Returns:
        ``(mean, std)`` or ``(mean, std, min, max)`` as Python floats. An empty ``x`` on every process gives
        NaN statistics rather than an error, so a logger can still print its row.
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    total, n = sum_all([np.sum(x), len(x)])
    mean = total / n if n > 0 else np.nan
    sq_dev = sum_all(np.sum((x - mean) ** 2))
    std = np.sqrt(sq_dev / n) if n > 0 else np.nan
    if with_min_and_max:
        local_min = np.min(x) if len(x) else np.inf
        local_max = np.max(x) if len(x) else -np.inf
        global_min = _allreduce(local_min, dist.ReduceOp.MIN)
        global_max = _allreduce(local_max, dist.ReduceOp.MAX)
        if n == 0:
            global_min = global_max = np.nan
        return float(mean), float(std), float(global_min), float(global_max)
    return float(mean), float(std)


def sync_params(module):
    """Copy rank 0's parameters to every process, so that all start from the same network."""
    if num_procs() == 1:
        return
    for p in module.parameters():
        dist.broadcast(p.data, src=0)


def avg_grads(module):
    """Average the gradients of ``module``'s parameters over all processes (call after backward)."""
    if num_procs() == 1:
        return
    for p in module.parameters():
        if p.grad is not None:
            dist.all_reduce(p.grad, op=dist.ReduceOp.SUM)
            p.grad /= num_procs()
