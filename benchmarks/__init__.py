"""Benchmarks: ``python -m benchmarks`` (what ``make bench`` runs).

``HYBRID_SMOKE=1`` runs every benchmark at a reduced size, once (the smoke run of CI): its numbers
mean nothing, and its tables go to a temporary directory, not ``benchmarks/results/``.
"""

import os
import time

#: reduced sizes, for a quick run that exercises every benchmark
SMOKE = os.environ.get("HYBRID_SMOKE", "0") not in ("", "0")


def best_cpu(fun, *args, repeat=1):
    """Best CPU (process) time of `repeat` runs of ``fun(*args)``, and the last result.

    Process time is robust to other load on the machine (it counts only this process).
    """
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.process_time()
        out = fun(*args)
        best = min(best, time.process_time() - t0)
    return best, out


def best_cpu_and_wall(fun, *args, repeat=1):
    """Best CPU time and best wall time of `repeat` runs of ``fun(*args)``, and the last result.

    For a run on several threads CPU time sums them all (the cost on one core); wall time is
    the time the user waits.
    """
    cpu, wall, out = float("inf"), float("inf"), None
    for _ in range(repeat):
        c0, w0 = time.process_time(), time.perf_counter()
        out = fun(*args)
        cpu, wall = min(cpu, time.process_time() - c0), min(wall, time.perf_counter() - w0)
    return cpu, wall, out
