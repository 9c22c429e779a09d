"""Benchmarks: ``python -m benchmarks`` (what ``make bench`` runs).

``HYBRID_SMOKE=1`` runs every benchmark at a reduced size, once (the smoke run of CI): its numbers
mean nothing, and its tables go to a temporary directory, not ``benchmarks/results/``.
"""

import os

#: reduced sizes, for a quick run that exercises every benchmark
SMOKE = os.environ.get("HYBRID_SMOKE", "0") not in ("", "0")
