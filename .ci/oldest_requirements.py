"""Print the oldest numpy and scipy that pyproject.toml allows, as pip pins (``numpy==1.24``).

The floors are read from ``[project] dependencies`` (one source of truth), so raising a floor
there moves CI's oldest-dependencies job with it; ``--extra NAME`` (repeatable) adds the floors
of that optional extra (``--extra symbolic``: sympy, so that the oldest job runs the tests of
hybrid.symbolic too). (A regular expression, not tomllib, so that it runs on Python 3.10 too.)
"""

from __future__ import annotations

import re
import sys
from pathlib import Path


def main(argv: list[str]) -> int:
    """Print the pins, space-separated; fail when a dependency has no ``>=`` floor."""
    text = (Path(__file__).resolve().parent.parent / "pyproject.toml").read_text()
    lists = ["dependencies"]
    while argv:
        if argv[0] != "--extra" or len(argv) < 2:
            print(f"usage: {sys.argv[0]} [--extra NAME]...", file=sys.stderr)
            return 1
        lists.append(argv[1])
        argv = argv[2:]
    deps = []
    for name in lists:
        block = re.search(rf"^{re.escape(name)}\s*=\s*\[(.*?)\]", text,
                          re.MULTILINE | re.DOTALL)
        if block is None:
            print(f"no `{name} = [...]` in pyproject.toml", file=sys.stderr)
            return 1
        deps += re.findall(r'"([^"]+)"', block[1])
    pins = []
    for dep in deps:
        m = re.fullmatch(r"\s*([A-Za-z0-9_.-]+)\s*>=\s*([0-9][0-9.]*)\s*", dep)
        if m is None:
            print(f"dependency {dep!r} has no plain `>=` floor", file=sys.stderr)
            return 1
        pins.append(f"{m[1]}=={m[2]}")
    print(" ".join(pins))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
