"""A seeded random sample of the engine's mutants, run with mutmut: an unbiased kill rate.

``make mutation`` (``N=200 SEED=1`` by default) runs this. The whole population (``[tool.mutmut]``
in ``pyproject.toml``: ``hybrid/_engine/*``, ``hybrid/_events.py``, ``hybrid/_bracket.py``) has
about 4000 mutants, and a surviving mutant costs a run of every selected test that reaches its
function, so the whole population does not fit a CI budget (a nightly job can run it with
``N=0``: every mutant). A uniform sample estimates the kill rate of the whole population with
a binomial standard error √(p(1 − p)/N) (about 2.5 points at N = 200, p = 0.85).

Steps: ``mutmut run`` with a filter that matches nothing generates the mutants (the
``mutants/*.meta`` files list them) and fails; the sample is drawn from the sorted names
with ``random.Random(SEED)``; ``mutmut run`` on the sample; the statuses are read back from
``mutmut results --all true`` and summarized per module (killed and timeout count as detected:
a timeout is a mutant that loops). ``--module=hybrid._exact`` draws the sample from the mutants
of that one module (``python .ci/mutation.py 100 7 --keep --module=hybrid._exact``).
"""

from __future__ import annotations

import collections
import json
import os
import random
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# mutmut wraps every mutated function in a trampoline that numba cannot compile (the kernel of
# hybrid._compiled compiles functions of hybrid._exact): the mutation runs take numba's
# pure-Python path, which runs the same code
os.environ.setdefault("NUMBA_DISABLE_JIT", "1")
MUTMUT = [sys.executable, "-m", "mutmut"]
DETECTED = {"killed", "timeout"}


def population() -> list[str]:
    """Every mutant name, sorted (generates the mutants when they are not there)."""
    if not list((ROOT / "mutants").rglob("*.meta")):
        subprocess.run([*MUTMUT, "run", "--max-children", "1", "no-such-mutant*"], cwd=ROOT,
                       capture_output=True, check=False)
    names = []
    for meta in sorted((ROOT / "mutants").rglob("*.meta")):
        names += json.loads(meta.read_text()).get("exit_code_by_key", {}).keys()
    if not names:
        raise SystemExit("mutmut generated no mutants: see `mutmut run` in the project root.")
    return sorted(names)


def statuses() -> dict[str, str]:
    """Status of every mutant mutmut knows, from ``mutmut results --all true``."""
    out = subprocess.run([*MUTMUT, "results", "--all", "true"], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout
    result = {}
    for line in out.splitlines():
        name, sep, status = line.strip().rpartition(": ")
        if sep:
            result[name] = status.strip()
    return result


def module_of(name: str) -> str:
    """``hybrid._engine._run`` of ``hybrid._engine._run.x_name__mutmut_3``."""
    return name.split(".x", 1)[0]


def main(argv: list[str]) -> int:
    """Run ``N`` sampled mutants (all with N = 0) with seed ``SEED``; print the summary."""
    flags = [a for a in argv if a.startswith("--")]
    argv = [a for a in argv if not a.startswith("--")]
    n = int(argv[0]) if argv else 200
    seed = int(argv[1]) if len(argv) > 1 else 1
    module = next((f.split("=", 1)[1] for f in flags if f.startswith("--module=")), None)
    if (ROOT / "mutants").exists() and "--keep" not in flags:
        shutil.rmtree(ROOT / "mutants")
    names = population()
    if module is not None:
        names = [name for name in names if module_of(name) == module]
        if not names:
            raise SystemExit(f"no mutant of module {module!r}.")
    sample = names if n == 0 else sorted(random.Random(seed).sample(names, min(n, len(names))))
    subprocess.run([*MUTMUT, "run", "--max-children", "1", *sample], cwd=ROOT, check=False)
    status = statuses()
    table = collections.defaultdict(collections.Counter)
    for name in sample:
        table[module_of(name)][status.get(name, "not run")] += 1
    print(f"{len(sample)} of {len(names)} mutants{f' of {module}' if module else ''} "
          f"(seed {seed}):")
    total = collections.Counter()
    for module in sorted(table):
        counts = table[module]
        total += counts
        detected = sum(counts[s] for s in DETECTED)
        print(f"  {module}: {detected} of {sum(counts.values())} detected {dict(counts)}")
    detected = sum(total[s] for s in DETECTED)
    print(f"detected: {detected} of {len(sample)} ({detected / len(sample):.1%})")
    survivors = [s for s in sample if status.get(s) not in DETECTED]
    print("survivors (inspect with `mutmut show NAME`):", *survivors, sep="\n  ")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
