"""One place for the look of every figure: fonts, sizes, colours, and saving PNG + PDF."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

OUTPUT = Path(__file__).resolve().parent / "output"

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


def figure(*args, **kwargs):
    """``plt.subplots`` with the house style."""
    return plt.subplots(*args, constrained_layout=True, **kwargs)


def save(fig, name: str) -> list[Path]:
    """Save `fig` as ``figures/output/<name>.png`` and ``.pdf``; return the paths."""
    OUTPUT.mkdir(parents=True, exist_ok=True)
    paths = [OUTPUT / f"{name}.{ext}" for ext in ("png", "pdf")]
    for p in paths:
        # no creation date in the PDF: regenerating an unchanged figure changes no file
        fig.savefig(p, metadata={"CreationDate": None} if p.suffix == ".pdf" else None)
    plt.close(fig)
    return paths
