"""bench/bench_update_ceiling.py: the matrix products of an update are recorded and replayed faithfully."""
import os.path as osp

import torch
from torch import nn

from bench_scripts import REPO, load_bench_script


def _ceiling(monkeypatch):
    monkeypatch.syspath_prepend(osp.join(REPO, "bench"))   # it imports bench_update and bench_off_policy
    return load_bench_script("bench_update_ceiling")


def test_the_products_of_a_forward_and_backward_pass_are_recorded_with_their_layouts(monkeypatch):
    ceiling = _ceiling(monkeypatch)
    torch.manual_seed(0)
    net = nn.Sequential(nn.Linear(3, 4), nn.ReLU(), nn.Linear(4, 2))
    batch = torch.randn(5, 3)
    recorder = ceiling.RecordOperators()
    with recorder:
        net(batch).square().sum().backward()
    names = [func.__name__ for func, _, _ in recorder.calls]
    # Forward: two addmm. Backward: both weight gradients and the hidden layer's input gradient (the batch
    # needs none), each an mm.
    assert sorted(names) == ["addmm.default", "addmm.default", "mm.default", "mm.default", "mm.default"]
    first_layer = recorder.calls[0][1]
    assert first_layer[1] == (torch.Size([5, 3]), (3, 1), torch.float32)
    assert first_layer[2] == (torch.Size([3, 4]), (1, 3), torch.float32)     # the weight, transposed: a view, not a copy

    run, gflop = ceiling.replay(recorder.calls)
    run()
    # 2 * m * k * n per product: 5x3x4 and 5x4x2 forward, 4x5x3 and 2x5x4 weight gradients, 5x2x4 input gradient.
    assert abs(gflop * 1e9 - 2 * (60 + 40 + 60 + 40 + 40)) < 1e-6


def test_replayed_operands_keep_each_products_shapes_and_strides(monkeypatch):
    ceiling = _ceiling(monkeypatch)
    a, b = torch.randn(6, 7), torch.randn(5, 7)
    recorder = ceiling.RecordOperators()
    with recorder:
        torch.mm(a, b.t())
        torch.add(a, 1.0)      # not a matrix product: not recorded
    assert len(recorder.calls) == 1
    run, _ = ceiling.replay(recorder.calls)
    again = ceiling.RecordOperators()
    with again:
        run()
    assert [layout for _, layout, _ in again.calls] == [layout for _, layout, _ in recorder.calls]
    assert again.calls[0][1] == [(torch.Size([6, 7]), (7, 1), torch.float32), (torch.Size([7, 5]), (1, 7), torch.float32)]


def test_an_adam_step_is_recorded_with_its_lists_of_tensors_and_replayed(monkeypatch):
    ceiling = _ceiling(monkeypatch)
    from spinup_lite.algos import off_policy

    net = nn.Linear(3, 2)
    optimizer = off_policy.FusedAdam(net.parameters(), lr=1e-3)
    net(torch.randn(4, 3)).sum().backward()
    recorder = ceiling.RecordOperators((ceiling.ADAM_STEP,))
    with recorder:
        optimizer.step()
    assert len(recorder.calls) == 1
    _, layout, kwargs = recorder.calls[0]
    params = layout[0]
    assert [p.shape for p in params] == [torch.Size([2, 3]), torch.Size([2])]
    assert kwargs["lr"] == 1e-3
    run, gflop = ceiling.replay(recorder.calls)
    assert gflop == 0
    again = ceiling.RecordOperators((ceiling.ADAM_STEP,))
    with again:
        run()
        run()
    assert [call[1] for call in again.calls] == [layout, layout]
