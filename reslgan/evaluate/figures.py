"""Evaluation figures (matplotlib Agg, PNG): the paper's Figs. 5-7, hips and feet over time, training curves, bars.

Every function draws one figure into a fresh ``Figure`` (no pyplot state, safe in parallel jobs) and
writes it atomically; each returns the path written.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from reslgan.common.plots import read_log, running_mean, save_figure
from reslgan.evaluate.turns import TurnTrace
from reslgan.inference.footfix import contact_segments
from reslgan.mocap.skeleton import CANONICAL

#: Joints of Fig. 5 (the paper plots the trunk: hips, spine, neck and head).
TRUNK_JOINTS = ("Hips", "Spine", "Neck1", "Head")
#: Fixed colours per method so every figure reads the same.
METHOD_COLOURS = {
    "input": "#000000", "real": "#000000", "reslgan": "#d62728", "no_recon": "#ff7f0e", "with_refine": "#9467bd",
    "offset": "#9edae5",
    "identity": "#7f7f7f", "gram": "#2ca02c", "baseline": "#1f77b4", "no_keep_root": "#8c564b", "no_pose_d": "#e377c2",
    "no_pairing": "#bcbd22", "no_feet": "#17becf", "no_smooth": "#aec7e8", "reslgan before foot fix": "#f7a6a6",
}  # fmt: skip


def _colour(method: str, k: int) -> str:
    return METHOD_COLOURS.get(method, f"C{k % 10}")


def _num(value: object) -> float:
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.nan


def time_domain(
    path: Path, fps: float, input_features: np.ndarray, outputs: Mapping[str, np.ndarray], title: str = ""
) -> Path:
    """Fig. 5: local height (y) and forward offset (z) of hips, spine, neck and head over time.

    ``input_features`` is the neutral input (T, 66); ``outputs`` maps a method to its stylised (T, 66).
    """
    joints = [CANONICAL.index(n) for n in TRUNK_JOINTS]
    fig = Figure(figsize=(11, 2.2 * len(joints) + 0.6))
    axes = fig.subplots(len(joints), 2, sharex=True, squeeze=False)
    series = {"input": input_features, **outputs}
    for r, j in enumerate(joints):
        for c, (axis, label) in enumerate(((1, "height y (m)"), (2, "forward z (m)"))):
            ax = axes[r][c]
            for k, (method, f) in enumerate(series.items()):
                f = np.asarray(f)
                t = np.arange(len(f)) / fps
                ax.plot(t, f[:, 3 * j + axis], color=_colour(method, k), lw=2.0 if method == "input" else 1.2,
                        ls="--" if method == "input" else "-", label=method)  # fmt: skip
            ax.set_ylabel(f"{CANONICAL.names[j]}\n{label}", fontsize=8)
            ax.tick_params(labelsize=7)
            if r == len(joints) - 1:
                ax.set_xlabel("time (s)", fontsize=8)
    axes[0][0].legend(fontsize=7, ncol=min(6, len(series)), loc="lower left", bbox_to_anchor=(0.0, 1.02))
    fig.suptitle(title or "trunk joints over time", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)


#: Fig. 8 rows: (joint, what) -> y label.
_FEET_ROWS = (("Hips", "height", "hips height (m)"), ("LeftToeBase", "height", "left toe height (m)"),
              ("RightToeBase", "height", "right toe height (m)"), ("LeftToeBase", "speed", "left toe speed (m/s)"),
              ("RightToeBase", "speed", "right toe speed (m/s)"))  # fmt: skip


def feet_time_domain(
    path: Path, fps: float, input_positions: np.ndarray, outputs: Mapping[str, np.ndarray], contacts: np.ndarray,
    title: str = "",
) -> Path:  # fmt: skip
    """Fig. 8: hips height, toe heights and toe horizontal speeds (world) over time, the input's contacts shaded.

    What the content promise looks like: where the input's toe is planted (grey spans) a stylised toe should
    be low and slow too. ``outputs`` maps a name to world positions (T, 21, 3); ``contacts`` (T, 4) are the
    input's (LeftFoot, LeftToeBase, RightFoot, RightToeBase).
    """
    series = {"input": np.asarray(input_positions), **{k: np.asarray(v) for k, v in outputs.items()}}
    fig = Figure(figsize=(11, 1.9 * len(_FEET_ROWS) + 0.6))
    axes = fig.subplots(len(_FEET_ROWS), 1, sharex=True, squeeze=False)[:, 0]
    column = {"LeftToeBase": 1, "RightToeBase": 3}
    for ax, (joint, what, label) in zip(axes, _FEET_ROWS, strict=True):
        j = CANONICAL.index(joint)
        if joint in column:
            for a, b in contact_segments(contacts[:, column[joint]]):
                ax.axvspan(a / fps, (b - 1) / fps, color="#cccccc", alpha=0.6, lw=0)
        for k, (name, pos) in enumerate(series.items()):
            t = np.arange(len(pos)) / fps
            if what == "height":
                y = pos[:, j, 1]
            else:
                y = np.linalg.norm(np.gradient(pos[:, j, [0, 2]], axis=0), axis=-1) * fps
            ax.plot(t, y, color=_colour(name, k), lw=2.0 if name == "input" else 1.1,
                    ls="--" if name == "input" else "-", label=name)  # fmt: skip
        ax.set_ylabel(label, fontsize=8)
        ax.tick_params(labelsize=7)
    axes[-1].set_xlabel("time (s); grey: the input's toe contacts", fontsize=8)
    axes[0].legend(fontsize=7, ncol=min(6, len(series)), loc="lower left", bbox_to_anchor=(0.0, 1.02))
    fig.suptitle(title or "hips and feet over time", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)


def turn_trace(path: Path, fps: float, traces: Mapping[str, TurnTrace], title: str = "") -> Path:
    """A turn's trunk lean and body heading over time, the input (dashed) against each output (``traces``: a name,
    e.g. the target style, to ``turns.trace`` of the input and that output), the input's curve shaded.

    What keeping a turn looks like: the output's heading on the input's, its lean on the same side of zero."""
    first = next(iter(traces.values()))
    fig = Figure(figsize=(11, 4.6))
    axes = fig.subplots(2, 1, sharex=True)
    t = np.arange(len(first.lean_in)) / fps
    for ax in axes:
        for a, b in contact_segments(first.turning != 0):
            ax.axvspan(a / fps, (b - 1) / fps, color="#e8e8e8", lw=0)
        ax.axhline(0.0, color="#999999", lw=0.6)
        ax.tick_params(labelsize=7)
    axes[0].plot(t, first.lean_in, color="#000000", lw=2.0, ls="--", label="input")
    axes[1].plot(t, first.heading_in, color="#000000", lw=2.0, ls="--", label="input")
    for k, (name, tr) in enumerate(traces.items()):
        axes[0].plot(t, tr.lean_out, color=f"C{k % 10}", lw=1.1, label=name)
        axes[1].plot(t, tr.heading_out, color=f"C{k % 10}", lw=1.1, label=name)
    axes[0].set_ylabel("trunk lean to the left (deg)", fontsize=8)
    axes[1].set_ylabel("body heading (deg)", fontsize=8)
    axes[1].set_xlabel("time (s); shaded: the input turns", fontsize=8)
    axes[0].legend(fontsize=7, ncol=min(8, len(traces) + 1), loc="lower left", bbox_to_anchor=(0.0, 1.02))
    fig.suptitle(title or "lean and heading on a turn", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)


def frequency_domain(
    path: Path,
    grid: np.ndarray,
    spectra: Mapping[str, np.ndarray],
    exemplar: np.ndarray,
    joints: Sequence[int],
    title: str = "",
) -> Path:
    """Fig. 6: Fourier magnitude of the style's key joints, each method (mean over clips) vs the exemplar.

    A spectrum named ``input`` (the neutral input) is drawn dashed grey.
    """
    n = len(joints)
    cols = min(n, 2)
    rows = math.ceil(n / cols)
    fig = Figure(figsize=(5.5 * cols, 2.6 * rows + 0.6))
    axes = np.asarray(fig.subplots(rows, cols, squeeze=False)).reshape(-1)
    for i, j in enumerate(joints):
        ax = axes[i]
        ax.plot(grid, exemplar[:, i], color="#000000", lw=2.4, label="style exemplar")
        for k, (method, spec) in enumerate(spectra.items()):
            dashed = method == "input"
            ax.plot(grid, spec[:, i], color="#555555" if dashed else _colour(method, k), lw=1.2,
                    ls="--" if dashed else "-", label="neutral input" if dashed else method)  # fmt: skip
        ax.set_title(CANONICAL.names[j], fontsize=9)
        ax.set_xlabel("frequency (Hz)", fontsize=8)
        ax.set_ylabel("|FFT| / T (m)", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes[n:]:
        ax.set_axis_off()
    axes[0].legend(fontsize=7)
    fig.suptitle(title or "key-joint spectra", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)


def grouped_bars(
    path: Path,
    rows: Sequence[Mapping[str, object]],
    metrics: Sequence[tuple[str, str]],
    methods: Sequence[str],
    title: str,
) -> Path:
    """One panel per metric (column, label), one bar per method, from per-method summary rows.

    Used for Fig. 7 (the ablation: full vs no_recon vs with_refine) and the all-methods bar chart.
    Missing or NaN values are left as gaps with "n/a".
    """
    by_method = {str(r["method"]): r for r in rows}
    methods = [m for m in methods if m in by_method]
    cols = min(len(metrics), 4)
    nrows = math.ceil(len(metrics) / cols)
    fig = Figure(figsize=(3.2 * cols, 2.8 * nrows + 0.5))
    axes = np.asarray(fig.subplots(nrows, cols, squeeze=False)).reshape(-1)
    for ax, (column, label) in zip(axes, metrics, strict=False):
        values = [_num(by_method[m].get(column)) for m in methods]
        x = np.arange(len(methods))
        heights = [0.0 if math.isnan(v) else v for v in values]
        ax.bar(x, heights, color=[_colour(m, k) for k, m in enumerate(methods)])
        upright = len(methods) > 5  # many bars: vertical labels, so neighbours' labels never overlap
        for xi, v in zip(x, values, strict=False):
            ax.text(xi, 0.0 if math.isnan(v) else v, "n/a" if math.isnan(v) else f" {v:.3g}", ha="center",
                    va="bottom", fontsize=6 if upright else 7, rotation=90 if upright else 0)  # fmt: skip
        if upright:
            ax.margins(y=0.25)  # room for the labels above the tallest bar
        ax.set_xticks(x)
        ax.set_xticklabels(methods, rotation=30, ha="right", fontsize=7)
        ax.set_title(label, fontsize=8)
        ax.tick_params(axis="y", labelsize=7)
    for ax in axes[len(metrics) :]:
        ax.set_axis_off()
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)


_TAB20 = matplotlib.colormaps["tab20"]
_NOT_LOSSES = ("step", "epoch", "lr", "lr_g", "lr_d", "seconds", "time")


def _is_loss_column(name: str) -> bool:
    """Loss components only: not the step counters, learning rates or timings (``*_s``)."""
    return name not in _NOT_LOSSES and not name.endswith("_s")


def training_curves(path: Path, logs: Mapping[str, Path]) -> Path:
    """One panel per training log (name → CSV): every loss column against step (smoothed when long)."""
    names = list(logs)
    if not names:
        raise ValueError("training_curves needs at least one log")
    cols = min(len(names), 2)
    rows = math.ceil(len(names) / cols)
    fig = Figure(figsize=(6.5 * cols, 3.2 * rows + 0.4))
    axes = np.asarray(fig.subplots(rows, cols, squeeze=False)).reshape(-1)
    for ax, name in zip(axes, names, strict=False):
        data = read_log(Path(logs[name]))
        x = data.get("step", np.arange(len(next(iter(data.values()), []))))
        curves = [(k, y) for k, y in data.items() if _is_loss_column(k) and not np.all(np.isnan(y))]
        for k, (key, y) in enumerate(curves):
            ok = ~np.isnan(y)
            xs, ys = x[ok], running_mean(y[ok])
            ax.plot(xs, ys, lw=1.0, label=key, color=_TAB20(k % 20), marker="." if ok.sum() < 30 else None)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("step", fontsize=8)
        ax.tick_params(labelsize=7)
        if ax.lines:
            ax.legend(fontsize=6, ncol=2)
            if all(np.nanmin(line.get_ydata()) > 0 for line in ax.lines):
                ax.set_yscale("log")
        else:
            ax.text(0.5, 0.5, "no numeric rows", ha="center", va="center", transform=ax.transAxes)
    for ax in axes[len(names) :]:
        ax.set_axis_off()
    fig.suptitle("training curves", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)


def style_bars(
    path: Path,
    rows: Sequence[Mapping[str, object]],
    method: str,
    metrics: Sequence[tuple[str, str]],
    goal_lines: Mapping[str, float] | None = None,
    title: str = "",
) -> Path:
    """One panel per metric (column, label), one bar per target style, for one method (its per-style rows: one
    row per style, so pass one action group).

    Where a style falls short is what a per-method mean hides (one style unrecognised pulls SRA down);
    ``goal_lines`` (column -> value) draws each goal as a dashed line. Shares (0..1) are drawn as %.
    """
    styles = [str(r["style"]) for r in rows if r["method"] == method and r["style"] != "all"]
    by_style = {str(r["style"]): r for r in rows if r["method"] == method}
    if not styles:
        raise ValueError(f"style_bars: no per-style rows of method {method!r}")
    if len(set(styles)) != len(styles):
        repeated = sorted({s for s in styles if styles.count(s) > 1})
        raise ValueError(f"style_bars: more than one row per style ({', '.join(repeated)}); pass one action group")
    fig = Figure(figsize=(min(11.0, 1.6 + 0.5 * len(styles) * len(metrics) + 1.2 * len(metrics)), 2.8))
    axes = fig.subplots(1, len(metrics), squeeze=False)[0]
    for k, (ax, (column, label)) in enumerate(zip(axes, metrics, strict=True)):
        values = [100.0 * _num(by_style[s].get(column)) for s in styles]
        x = np.arange(len(styles))
        ax.bar(x, [0.0 if math.isnan(v) else v for v in values], color=f"C{k}")
        for xi, v in zip(x, values, strict=True):
            ax.text(xi, 0.0 if math.isnan(v) else v, "n/a" if math.isnan(v) else f"{v:.0f}", ha="center",
                    va="bottom", fontsize=7)  # fmt: skip
        goal = (goal_lines or {}).get(column)
        if goal is not None:
            ax.axhline(100.0 * goal, color="#444444", ls="--", lw=1.0)
            ax.text(len(styles) - 0.5, 100.0 * goal, f"goal {100 * goal:.0f} %", ha="right", va="bottom", fontsize=7,
                    color="#444444")  # fmt: skip
        ax.set_ylim(0, 112)
        ax.set_xticks(x)
        ax.set_xticklabels(styles, rotation=30 if len(styles) > 4 else 0, ha="right" if len(styles) > 4 else "center",
                           fontsize=7)  # fmt: skip
        ax.set_title(label, fontsize=8)
        ax.set_ylabel("%", fontsize=8)
        ax.tick_params(axis="y", labelsize=7)
    fig.suptitle(title or f"{method}: per target style", fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path)


def posture_poses(path: Path, base: np.ndarray, changes: Mapping[str, tuple[np.ndarray, np.ndarray]],
                  title: str = "") -> Path:  # fmt: skip
    """Per style (a column), the mean pose from the side (top) and from the front (bottom): the inputs' mean pose
    ``base`` (63,) (grey), plus the output's mean change (red) and plus the real style's mean change from neutral
    (black, dashed); ``changes``: style -> (output change (63,), real change (63,)), facing-frame local positions
    (m).

    Why a picture: a share and a cosine say how much of the real stoop an output carries, a figure shows where
    it is missing (a head not forward enough, knees not bent).
    """
    parents = CANONICAL.parents
    styles = list(changes)
    if not styles:
        raise ValueError("posture_poses: no style to draw")
    fig = Figure(figsize=(1.5 * len(styles) + 0.6, 5.4))
    axes = fig.subplots(2, len(styles), squeeze=False)
    base = np.asarray(base, np.float64).reshape(-1, 3)
    for k, style in enumerate(styles):
        out, real = (np.asarray(c, np.float64).reshape(-1, 3) for c in changes[style])
        poses = (("input", base, "#9a9a9a", "-"), ("output", base + out, "#d62728", "-"),
                 ("real style", base + real, "#000000", "--"))  # fmt: skip
        for ax, axis, view in ((axes[0, k], 2, "side"), (axes[1, k], 0, "front")):
            for label, pose, colour, ls in poses:
                for j, parent in enumerate(parents):
                    if parent >= 0:
                        ax.plot([pose[parent, axis], pose[j, axis]], [pose[parent, 1], pose[j, 1]], color=colour,
                                ls=ls, lw=1.1, label=label if j == 1 else None)  # fmt: skip
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_xticks([])
            ax.tick_params(axis="y", labelsize=6)
            ax.set_title(f"{style}, {view}", fontsize=8)
    axes[0, 0].set_ylabel("height (m), facing right", fontsize=7)
    axes[1, 0].set_ylabel("height (m), facing you", fontsize=7)
    axes[0, -1].legend(fontsize=6, loc="upper right")
    fig.suptitle(title, fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path)
