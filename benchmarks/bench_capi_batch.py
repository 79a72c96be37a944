"""Batch inference through libposemend's C ABI (posemend_model_run_inputs, via the Python binding):
the median time of the live model on N random input rows, and the outputs saved for comparing two
builds of the library (e.g. before and after a change; numpy.load both and subtract).

Usage: python3 benchmarks/bench_capi_batch.py LIBRARY OUT.npy [reps=15] [rows=2048] [model=models/live.pmd]
The path (POSEMEND_ISA) and the thread count (OMP_NUM_THREADS, read by nn/threads.h) come from the
environment. No assertions: figures to read."""
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "infer", "python"))
import posemend  # noqa: E402
from posemend import _library  # noqa: E402


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    _library.load_library(sys.argv[1])
    reps = int(sys.argv[3]) if len(sys.argv) > 3 else 15
    rows = int(sys.argv[4]) if len(sys.argv) > 4 else 2048
    model = posemend.Model(sys.argv[5] if len(sys.argv) > 5 else os.path.join(HERE, "..", "models", "live.pmd"), "fp32")
    x = (np.random.default_rng(1).standard_normal((rows, model.input_count)) * 0.1).astype(np.float32)
    out = model.run_inputs(x)
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        model.run_inputs(x)
        times.append(time.perf_counter() - t0)
    np.save(sys.argv[2], out)
    times.sort()
    print(f"{sys.argv[1]}: POSEMEND_ISA={os.environ.get('POSEMEND_ISA', '')} OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', '')}: "
          f"{rows} rows, median {times[len(times) // 2] * 1e3:.2f} ms, min {times[0] * 1e3:.2f} ms")


if __name__ == "__main__":
    main()
