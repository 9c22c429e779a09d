"""One place for the look of every figure: fonts, sizes, colours, and saving PNG + PDF.

Environment: ``HYBRID_SMOKE=1`` makes every figure at a reduced size (the smoke run of CI) and
saves it to a fresh temporary directory instead of ``figures/output/``; ``HYBRID_FIGURES_DIR``
sets the output directory in either mode.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

#: reduced sizes, for a quick run that exercises every code path of every figure
SMOKE = os.environ.get("HYBRID_SMOKE", "0") not in ("", "0")
_OUTPUT = Path(__file__).resolve().parent / "output"
_smoke_dir: list[Path] = []

COLORS = {
    "analytic": "#1f3b73",
    "numeric": "#d1495b",
    "shaded": "#edae49",
    "grey": "#8d8d8d",
    "stable": "#00798c",
    "unstable": "#d1495b",
}

plt.rcParams.update({
    "figure.figsize": (6.0, 4.0),
    "figure.dpi": 110,
    "savefig.dpi": 150,
    "font.size": 10,
    "axes.labelsize": 11,
    "axes.titlesize": 11,
    "legend.fontsize": 9,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "lines.linewidth": 1.6,
})


def sized(full, smoke):
    """`full` normally, `smoke` under ``HYBRID_SMOKE=1``."""
    return smoke if SMOKE else full


def output_dir() -> Path:
    """Where figures are saved.

    ``HYBRID_FIGURES_DIR`` if set, else a temporary directory (smoke run) or
    ``figures/output/``.
    """
    if os.environ.get("HYBRID_FIGURES_DIR"):
        return Path(os.environ["HYBRID_FIGURES_DIR"])
    if not SMOKE:
        return _OUTPUT
    if not _smoke_dir:
        _smoke_dir.append(Path(tempfile.mkdtemp(prefix="hybrid-smoke-figures-")))
    return _smoke_dir[0]


def figure(*args, **kwargs):
    """``plt.subplots`` with the house style."""
    return plt.subplots(*args, constrained_layout=True, **kwargs)


def save(fig, name: str) -> list[Path]:
    """Save `fig` as ``<name>.png`` and ``.pdf`` in :func:`output_dir`; return the paths."""
    out = output_dir()
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / f"{name}.{ext}" for ext in ("png", "pdf")]
    for p in paths:
        # no creation date in the PDF: regenerating an unchanged figure changes no file
        fig.savefig(p, metadata={"CreationDate": None} if p.suffix == ".pdf" else None)
    plt.close(fig)
    return paths
