"""Regenerate every figure: ``python -m figures`` (what ``make figures`` runs).

Each ``figures/fig*.py`` module defines ``main()``; they run in name order.
"""

from __future__ import annotations

import importlib
import pkgutil
import sys
import time
from pathlib import Path


def main(argv: list[str]) -> int:
    """Make the figures whose names contain one of `argv` (all by default); return 0."""
    here = Path(__file__).resolve().parent
    names = sorted(m.name for m in pkgutil.iter_modules([str(here)]) if m.name.startswith("fig"))
    if argv:
        names = [n for n in names if any(a in n for a in argv)]
    for name in names:
        t0 = time.perf_counter()
        module = importlib.import_module(f"figures.{name}")
        paths = module.main()
        print(f"{name}: {time.perf_counter() - t0:6.1f} s -> "
              + ", ".join(str(p) for p in (paths or [])))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
