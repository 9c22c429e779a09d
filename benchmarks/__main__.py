"""Run every benchmark: ``python -m benchmarks`` (what ``make bench`` runs).

Each ``benchmarks/bench_*.py`` module defines ``main() -> str`` returning a markdown table of
ratios measured in the same run. The tables are printed and written to
``benchmarks/results/latest.md`` (the whole run) and ``benchmarks/results/<name>.md`` (each
benchmark's own, so that running one benchmark keeps the others' last tables).
"""

from __future__ import annotations

import importlib
import pkgutil
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks import SMOKE


def _commit(here: Path) -> str:
    """The short commit of the working tree (``+`` if it has changes), or "" outside git."""
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=here, text=True,
                              capture_output=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=here, text=True, capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return ""
    return f", commit {head}{'+' if dirty.strip() else ''}"


def main(argv: list[str]) -> int:
    """Run the benchmarks whose names contain one of `argv` (all by default); return 0."""
    here = Path(__file__).resolve().parent
    names = sorted(m.name for m in pkgutil.iter_modules([str(here)])
                   if m.name.startswith("bench_"))
    if argv:
        names = [n for n in names if any(a in n for a in argv)]
    out = [f"# Benchmarks ({time.strftime('%Y-%m-%d')}{_commit(here)}, Python "
           f"{platform.python_version()}, {platform.machine()})", ""]
    results = Path(tempfile.mkdtemp(prefix="hybrid-smoke-bench-")) if SMOKE else here / "results"
    results.mkdir(exist_ok=True)
    for name in names:
        module = importlib.import_module(f"benchmarks.{name}")
        t0 = time.perf_counter()
        table = module.main()
        section = [f"## {name} ({time.perf_counter() - t0:.0f} s)", "",
                   (module.__doc__ or "").strip().splitlines()[0], "", table, ""]
        out += section
        print("\n".join(section), flush=True)
        (results / f"{name}.md").write_text("\n".join([out[0], ""] + section))
    (results / "latest.md").write_text("\n".join(out))
    print(f"written to {results / 'latest.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
