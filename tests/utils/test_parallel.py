import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import torch

from spinup_lite.utils import parallel


def test_single_process_helpers_are_identity():
    assert parallel.proc_id() == 0 and parallel.num_procs() == 1
    assert parallel.avg(3.0) == 3.0
    np.testing.assert_array_equal(parallel.sum_all(np.array([1.0, 2.0])), [1.0, 2.0])
    mean, std, lo, hi = parallel.statistics_scalar([1.0, 2.0, 3.0, 4.0], with_min_and_max=True)
    assert (mean, lo, hi) == (2.5, 1.0, 4.0)
    assert std == pytest.approx(np.std([1, 2, 3, 4]))
    assert all(np.isnan(parallel.statistics_scalar([], with_min_and_max=True)))


def test_fork_is_a_no_op_for_one_process():
    parallel.fork(1)  # would exit the test process otherwise


def test_fork_is_parallels_and_its_module_imports_no_torch():
    """run_entrypoint's launcher of --num_cpu N imports fork from relaunch so that it never loads torch."""
    from spinup_lite.utils import relaunch

    assert parallel.fork is relaunch.fork
    probe = "import sys; import spinup_lite.utils.relaunch; print('torch' in sys.modules)"
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "False"


WORKER = textwrap.dedent("""
    import sys, json, numpy as np, torch
    from torch import nn
    from spinup_lite.utils import parallel
    parallel.fork(2)
    parallel.setup_pytorch_for_parallel()
    rank = parallel.proc_id()
    torch.manual_seed(rank)                        # different initial weights on each rank...
    net = nn.Linear(3, 1)
    parallel.sync_params(net)                      # ...until rank 0's are copied to all
    loss = net(torch.full((4, 3), float(rank + 1))).sum()
    loss.backward()
    parallel.avg_grads(net)
    stats = parallel.statistics_scalar(np.arange(rank * 2 + 1.0), with_min_and_max=True)
    out = dict(rank=rank, size=parallel.num_procs(), weight=net.weight.tolist(),
               grad=net.weight.grad.tolist(), avg=parallel.avg(float(rank)), stats=stats)
    with open(sys.argv[1] + "/rank%d.json" % rank, "w") as f:
        json.dump(out, f)
    parallel.leave_group()
""")


def test_two_processes_share_parameters_gradients_and_statistics(tmp_path):
    script = tmp_path / "worker.py"
    script.write_text(WORKER)
    env = {k: v for k, v in os.environ.items() if k not in ("RANK", "WORLD_SIZE")}
    proc = subprocess.run([sys.executable, str(script), str(tmp_path)], env=env, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    import json
    r0 = json.loads((tmp_path / "rank0.json").read_text())
    r1 = json.loads((tmp_path / "rank1.json").read_text())
    assert r0["size"] == r1["size"] == 2
    assert r0["weight"] == r1["weight"]
    # d(sum of outputs)/dW = sum over the batch of the input: 4*1 on rank 0 and 4*2 on rank 1 -> average 6.
    assert r0["grad"] == r1["grad"] == [[6.0, 6.0, 6.0]]
    assert r0["avg"] == r1["avg"] == 0.5
    # rank 0 holds [0], rank 1 holds [0, 1, 2]: mean 0.75 over the four values.
    mean, std, lo, hi = r0["stats"]
    assert r0["stats"] == r1["stats"]
    assert mean == pytest.approx(0.75) and (lo, hi) == (0.0, 2.0)
    assert std == pytest.approx(np.std([0, 0, 1, 2]))


def test_a_failing_rank_fails_the_whole_fork(tmp_path):
    script = tmp_path / "fail.py"
    script.write_text(textwrap.dedent("""
        from spinup_lite.utils import parallel
        parallel.fork(2)
        parallel.setup_pytorch_for_parallel()
        if parallel.proc_id() == 1:
            raise SystemExit(3)
        import torch.distributed as dist
        dist.barrier()  # rank 0 would wait forever without fork stopping it
    """))
    env = {k: v for k, v in os.environ.items() if k not in ("RANK", "WORLD_SIZE")}
    proc = subprocess.run([sys.executable, str(script)], env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 3
