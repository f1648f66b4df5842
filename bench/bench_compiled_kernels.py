"""Why ``torch.compile`` made the off-policy updates slower here: one element-wise kernel, eager and compiled.

    python bench/bench_compiled_kernels.py            # a ReLU, its backward mask, and both, on a 100 x 400 batch

A compiled training step saves, for each ReLU, the mask of its inactive units for the backward pass
(``output <= 0``, a bool tensor). On this machine (AVX2, torch 2.13) inductor's vectorised C++ kernel that
stores such a mask is about 15 times slower than eager PyTorch's, and a SAC update of (400, 300) networks has
several of them (``bench/README.md``, 2026-12-24). This script times the kernels alone, eager and compiled,
with inductor's default vector width and with ``cpp.simdlen=1`` (scalar code), in CPU microseconds per call
(one torch thread; the compiled call includes TorchDynamo's guard check, some tens of microseconds).
Compiling uses a fresh cache folder so that each setting really compiles.
"""
import os
import sys
import tempfile
import time

import torch


def per_call_us(fn, x, calls=2000):
    fn(x)
    start = time.thread_time()
    for _ in range(calls):
        fn(x)
    return (time.thread_time() - start) / calls * 1e6


def relu(x):
    return x.relu()


def mask(x):
    return x <= 0


def relu_and_mask(x):
    y = x.relu()
    return y, y <= 0


def main():
    torch.set_num_threads(1)
    x = torch.randn(100, 400)
    settings = {"default": {}, "cpp.simdlen=1": {"cpp.simdlen": 1}}
    print("CPU capability %s, torch %s; CPU us per call on a 100 x 400 float tensor" % (
        torch.backends.cpu.get_cpu_capability(), torch.__version__))
    for fn in (relu, mask, relu_and_mask):
        row = ["%-14s eager %6.1f" % (fn.__name__, per_call_us(fn, x))]
        for name, options in settings.items():
            torch._dynamo.reset()
            compiled = torch.compile(fn, options=options)
            row.append("compiled (%s) %6.1f" % (name, per_call_us(compiled, x)))
        print(", ".join(row))


if __name__ == "__main__":
    os.environ.setdefault("TORCHINDUCTOR_CACHE_DIR", tempfile.mkdtemp(prefix="inductor_kernels_"))
    sys.exit(main())
