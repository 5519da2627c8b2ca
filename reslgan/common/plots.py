"""Figure plumbing shared by training and evaluation: atomic PNG writing, training-log CSVs, loss curves.

Every figure is drawn into its own ``matplotlib.figure.Figure`` with the Agg canvas, never through
pyplot: no global state, so parallel jobs and long evaluations cannot leak or mix figures.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from reslgan.common.atomic import atomic_output


def save_figure(fig: Figure, path: str | Path, dpi: int = 100) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically (temporary name, then rename)."""
    path = Path(path)
    FigureCanvasAgg(fig)
    with atomic_output(path) as tmp, open(tmp, "wb") as fh:
        fig.savefig(fh, format="png", dpi=dpi)
    return path


def read_log(path: str | Path) -> dict[str, np.ndarray]:
    """Numeric columns of a training log CSV (``step``, ``epoch``, loss components...); blanks are NaN.

    A column with a non-numeric value is left out (so a text column never breaks a plot).
    """
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        return {}
    out: dict[str, np.ndarray] = {}
    for key in rows[0]:
        try:
            out[key] = np.array([float(r[key]) if r[key] not in ("", None) else math.nan for r in rows])
        except ValueError:
            continue
    return out


def running_mean(y: np.ndarray, points: int = 200) -> np.ndarray:
    """Running mean over ~len/points samples (same length), so curves of thousands of noisy steps stay readable."""
    k = len(y) // points
    if k < 2:
        return y
    pad = np.concatenate([np.full(k // 2, y[0]), y, np.full(k - 1 - k // 2, y[-1])])
    return np.convolve(pad, np.ones(k) / k, mode="valid")


def loss_curves(log_path: str | Path, png_path: str | Path, columns: Sequence[str], title: str) -> Path:
    """One panel per loss column of a training log against step: raw (faint) and a running mean."""
    data = read_log(log_path)
    columns = [c for c in columns if c in data and np.isfinite(data[c]).any()]
    n = max(1, len(columns))
    ncols = min(3, n)
    nrows = math.ceil(n / ncols)
    fig = Figure(figsize=(4.2 * ncols, 2.8 * nrows))
    axes = fig.subplots(nrows, ncols, squeeze=False)
    for ax, col in zip(axes.flat[: len(columns)], columns, strict=True):
        ok = np.isfinite(data[col])
        step, y = data["step"][ok], data[col][ok]
        ax.plot(step, y, lw=0.5, alpha=0.4, color="tab:blue")
        ax.plot(step, running_mean(y, 50), lw=1.2, color="tab:blue")
        ax.set_title(col, fontsize=9)
        ax.set_xlabel("step", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(columns) :]:
        ax.axis("off")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return save_figure(fig, png_path, dpi=90)
