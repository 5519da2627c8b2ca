"""Tables (Markdown, CSV, HTML) and the one-file HTML report of an evaluation run.

The report is a single self-contained page: figures and sample GIFs are embedded as base64 data
URIs, so it can be mailed or archived without the folder beside it.
"""

from __future__ import annotations

import base64
import csv
import html
import io
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from reslgan.atomic import write_text
from reslgan.evaluate.aggregate import HEADLINE_COLUMNS, PACE_COLUMNS, STRENGTH_COLUMNS
from reslgan.evaluate.aggregate import PER_STYLE_COLUMNS as STYLE_TABLE_COLUMNS

_MIME = {".png": "image/png", ".gif": "image/gif", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}

_CSS = """
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; margin: 2em auto; max-width: 1200px;
       color: #222; padding: 0 1em; }
h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #ccc; margin-top: 2em; } h3 { margin-top: 1.4em; }
table { border-collapse: collapse; font-size: 0.82em; margin: 0.6em 0 1.2em; }
th, td { border: 1px solid #ddd; padding: 3px 7px; text-align: right; }
th { background: #f3f3f3; } td:first-child, th:first-child { text-align: left; }
.warning { background: #fde2e1; border: 2px solid #c0392b; color: #7b1d14; padding: 0.8em 1em; font-weight: bold;
           margin: 1em 0; }
.note { background: #fff7dd; border-left: 4px solid #e0b000; padding: 0.5em 1em; margin: 0.6em 0; }
figure { display: inline-block; margin: 0.5em; vertical-align: top; }
figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { font-size: 0.8em; color: #555; }
pre { background: #f7f7f7; padding: 0.8em; overflow-x: auto; font-size: 0.8em; }
"""


def format_value(value: object, digits: int = 4) -> str:
    """Numbers to ``digits`` significant figures (NaN as "n/a"), booleans and strings as they are."""
    if value is None:
        return ""
    if isinstance(value, bool | np.bool_):
        return str(bool(value))
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        if math.isnan(value):
            return "n/a"
        return f"{float(value):.{digits}g}"
    return str(value)


def markdown_table(rows: Sequence[Mapping[str, object]], columns: Sequence[str]) -> str:
    """A GitHub-flavoured Markdown table of the given columns."""
    lines = ["| " + " | ".join(columns) + " |", "|" + "|".join("---" for _ in columns) + "|"]
    for row in rows:
        cells = [format_value(row.get(c)).replace("|", "\\|") for c in columns]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def csv_text(rows: Sequence[Mapping[str, object]], columns: Sequence[str]) -> str:
    """CSV with full-precision numbers (NaN written as empty)."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(columns), extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    for row in rows:
        out = {}
        for c in columns:
            v = row.get(c)
            out[c] = "" if v is None or (isinstance(v, float) and math.isnan(v)) else v
        writer.writerow(out)
    return buf.getvalue()


def html_table(rows: Sequence[Mapping[str, object]], columns: Sequence[str]) -> str:
    head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(format_value(r.get(c)))}</td>" for c in columns) + "</tr>" for r in rows
    )
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def data_uri(path: Path) -> str:
    """The file as a ``data:`` URI (PNG, GIF or JPEG)."""
    path = Path(path)
    mime = _MIME.get(path.suffix.lower())
    if mime is None:
        raise ValueError(f"{path}: cannot embed files of type {path.suffix!r} in the report")
    return f"data:{mime};base64," + base64.b64encode(path.read_bytes()).decode("ascii")


@dataclass
class Report:
    """An HTML page built block by block, then written atomically with ``write``."""

    title: str
    blocks: list[str] = field(default_factory=list)

    def heading(self, text: str, level: int = 2) -> None:
        self.blocks.append(f"<h{level}>{html.escape(text)}</h{level}>")

    def text(self, text: str) -> None:
        self.blocks.append(f"<p>{html.escape(text)}</p>")

    def note(self, text: str) -> None:
        self.blocks.append(f'<div class="note">{html.escape(text)}</div>')

    def warning(self, text: str) -> None:
        self.blocks.append(f'<div class="warning">⚠ {html.escape(text)}</div>')

    def table(self, rows: Sequence[Mapping[str, object]], columns: Sequence[str]) -> None:
        self.blocks.append(html_table(rows, columns))

    def pre(self, text: str) -> None:
        self.blocks.append(f"<pre>{html.escape(text)}</pre>")

    def image(self, path: Path, caption: str = "", width: int | None = None) -> None:
        style = f' style="max-width:{width}px"' if width else ""
        cap = f"<figcaption>{html.escape(caption)}</figcaption>" if caption else ""
        self.blocks.append(f'<figure{style}><img src="{data_uri(path)}" alt="{html.escape(caption)}">{cap}</figure>')

    def render(self) -> str:
        return (
            '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            f"<title>{html.escape(self.title)}</title><style>{_CSS}</style></head><body>"
            f"<h1>{html.escape(self.title)}</h1>\n" + "\n".join(self.blocks) + "\n</body></html>\n"
        )

    def write(self, path: Path) -> Path:
        write_text(path, self.render())
        return Path(path)


# ------------------------------------------------------------------------------ the evaluation's summary and page

#: Columns of the per-method (× action group) and per-method × style tables.
OVERVIEW_COLUMNS = (
    "method", "group", "n", "SRA", "SRA_pose", "CRA", "FMD", "spectral_dist", "gram_dist", "traj_err_m",
    "traj_end_err_m", "fwd_vel_err", "turn_vel_err", "joint_vel_err", "jitter", "jitter_ratio", "skating_ratio",
    "skating_before_fix", "skating_input", "raw_bone_err_max", "export_bone_err_max", "ms",
)  # fmt: skip
PER_STYLE_COLUMNS = (
    "method", "style", "n", "SRA", "SRA_pose", "CRA", "FMD", "spectral_dist", "traj_end_err_m", "joint_vel_err",
    "jitter", "jitter_ratio", "skating_ratio", "skating_before_fix", "raw_bone_err_mean",
)  # fmt: skip
TIMING_COLUMNS = ("method", "device", "runs", "ms_per_clip", "frames_per_s")

LEGEND = " ".join((
    "n: outputs measured (clips × styles). group: walk+turn (walks and turns) and run (runs) apart, all: both.",
    "SRA: share of outputs the style classifier assigns to the target style; SRA_pose: the same by a classifier",
    "that sees only the local pose (no root velocities), so a changed speed cannot pass for a style.",
    "CRA: share whose action the action classifier still recognises.",
    "FMD: Fréchet distance between style-classifier features of output windows and of real train windows of the",
    "target style and action group (a method's FMD: mean over styles).",
    "spectral_dist: L1 between key-joint Fourier magnitudes of the output and of the style's exemplars (m).",
    "gram_dist: relative Gram-matrix distance of refine-net activations to the exemplars'.",
    "Content errors are against the neutral input, on the exported motion: traj_err_m is the mean distance between",
    "the root paths and traj_end_err_m the end-point displacement, per 4-s window.",
    "jitter: mean joint acceleration (m/s²); jitter_ratio: output / input.",
    "skating_ratio: share of frames where a toe within 5 cm of its floor moves faster than 0.5 m/s, on the exported",
    "motion (after the foot fix); skating_before_fix: before it; skating_input: the input's.",
    "raw bone error: decoded network output; export: after IK -> BVH -> FK.",
    "Method 'real': real clips of the style (no input, so no content errors): the reference for skating, jitter,",
    "spectra and FMD.",
))


@dataclass
class EvaluationSummary:
    """Everything the summary and the report show, gathered by ``reslgan.evaluate.run``."""

    rows: list[dict]  # per method × style and per method × group (style "all") summary rows
    headline: list[dict]  # ``aggregate.headline_rows``
    accuracy: dict[str, dict]  # classifier label -> accuracy dict (n, accuracy, balanced_accuracy, per_class, ...)
    inputs: str
    styles: list[str]
    methods: list[str]
    fps: float
    timing: list[dict]
    env: dict
    export_max: float
    deviation_max: float
    notes: list[str]
    min_style_accuracy: float = 0.8
    per_style: list[dict] = field(default_factory=list)  # ``aggregate.per_style_rows``
    strength: list[dict] = field(default_factory=list)  # ``aggregate.strength_rows`` of each strength
    pace: list[dict] = field(default_factory=list)  # ``aggregate.pace_row`` per style (``--pace style``)


def accuracy_lines(summary: EvaluationSummary) -> tuple[list[str], list[str]]:
    """Markdown lines about the classifiers, and the warnings to show loudly."""
    lines, warnings = [], []
    for label, acc in summary.accuracy.items():
        if acc["n"] == 0:
            lines.append(f"- {label} classifier: the test split has no windows; accuracy not measured")
            warnings.append(f"the {label} classifier could not be tested (no real test windows)")
            continue
        lines.append(f"- {label} classifier: **{acc['accuracy']:.1%}** window accuracy, {acc['balanced_accuracy']:.1%} "
                     f"balanced, on {acc['n']} real test windows ({len(acc['classes'])} classes)")  # fmt: skip
        if acc["no_test_windows"]:
            lines.append(f"  - no test windows for: {', '.join(acc['no_test_windows'])} (accuracy unknown there)")
    style = summary.accuracy.get("style", {})
    if style.get("n", 0) and not style["accuracy"] >= summary.min_style_accuracy:
        warnings.append(
            f"STYLE CLASSIFIER ACCURACY {style['accuracy']:.1%} IS BELOW {summary.min_style_accuracy:.0%} ON REAL "
            "TEST WINDOWS: the style recognition accuracy (SRA) of the methods means little"
        )
    return lines, warnings


def per_class_rows(accuracy: Mapping[str, dict]) -> list[dict]:
    rows = []
    for label, acc in accuracy.items():
        for c in acc["classes"]:
            pc = acc["per_class"].get(c)
            rows.append({"classifier": label, "class": c, "test_windows": pc["n"] if pc else 0,
                         "accuracy": pc["accuracy"] if pc else "no test windows"})  # fmt: skip
    return rows


def summary_markdown(summary: EvaluationSummary) -> str:
    """summary.md: classifier accuracies first (with the warning), then the tables, timing and export check."""
    acc_lines, warnings = accuracy_lines(summary)
    env = summary.env
    out = ["# reslgan evaluation summary", ""]
    out += [f"> **WARNING: {w}**" for w in warnings] + ([""] if warnings else [])
    out += ["## Classifiers (real test windows)", "", *acc_lines, ""]
    out += [f"Inputs: {summary.inputs}; target styles: {', '.join(summary.styles)}; methods: "
            f"{', '.join(summary.methods)}; {summary.fps:g} fps.", ""]  # fmt: skip
    if summary.notes:
        out += ["## Notes", "", *[f"- {n}" for n in summary.notes], ""]
    out += ["## Headline (means over target styles and clips; walks and turns apart from runs)", ""]
    out.append(markdown_table(summary.headline, HEADLINE_COLUMNS))
    out += ["", "## Per method and action group", ""]
    out.append(markdown_table([r for r in summary.rows if r["style"] == "all"], OVERVIEW_COLUMNS))
    if summary.per_style:
        out += ["", "## Per style, walks and turns (SRA, pose-only SRA, FMD and FMD / identity's)", ""]
        out.append(markdown_table([r for r in summary.per_style if r["group"] == "walk+turn"],
                                  STYLE_TABLE_COLUMNS))  # fmt: skip
    if summary.strength:
        out += ["", "## Style strength (the full model at `--strength S`: style against content)", ""]
        out.append(markdown_table(summary.strength, STRENGTH_COLUMNS))
    if summary.pace:
        out += ["", "## `--pace style` (walks and turns: the whole input time-warped to the style's pace first)", ""]
        out.append(markdown_table(summary.pace, PACE_COLUMNS))
    out += ["", "## Per method × style (all action groups)", ""]
    out.append(markdown_table([r for r in summary.rows if r["style"] != "all" and r["group"] == "all"],
                              PER_STYLE_COLUMNS))  # fmt: skip
    out += ["", f"## Timing ({env['device']}, {env['cpu_threads']} CPU threads, torch {env['torch']})", ""]
    out.append(markdown_table(summary.timing, TIMING_COLUMNS))
    out += ["", "## Export check (positions -> IK -> BVH motion -> FK)", "",
            f"- max exported bone-length error: {summary.export_max:.3g} m (must be <= 1e-6)",
            f"- max deviation of the exported FK from the decoded output: {summary.deviation_max:.3g} m", "",
            LEGEND, ""]  # fmt: skip
    return "\n".join(out)


def write_report(
    path: Path,
    summary: EvaluationSummary,
    *,
    figures: Sequence[tuple[Path, str]],
    gifs: Sequence[tuple[Path, str]],
    data_counts: Sequence[Mapping[str, object]],
    configs: Sequence[tuple[str, object]],
) -> Path:
    """report.html: the summary's content plus figures, sample GIFs, data counts and the configuration used."""
    rep = Report("reslgan evaluation")
    acc_lines, warnings = accuracy_lines(summary)
    for w in warnings:
        rep.warning(w)
    rep.heading("Classifiers (real test windows)")
    for line in acc_lines:
        rep.text(line.strip().lstrip("- ").replace("**", ""))
    rep.table(per_class_rows(summary.accuracy), ("classifier", "class", "test_windows", "accuracy"))
    rep.text(f"Inputs: {summary.inputs}; target styles: {', '.join(summary.styles)}; methods: "
             f"{', '.join(summary.methods)}; {summary.fps:g} fps.")  # fmt: skip
    for n in summary.notes:
        rep.note(n)
    rep.heading("Headline")
    rep.text("Means over target styles and clips, walks and turns apart from runs; skating and jitter of the output "
             "beside its input's and real clips'.")
    rep.table(summary.headline, HEADLINE_COLUMNS)
    rep.heading("Per method and action group")
    rep.table([r for r in summary.rows if r["style"] == "all"], OVERVIEW_COLUMNS)
    rep.heading("Per method × style")
    rep.table([r for r in summary.rows if r["style"] != "all"], PER_STYLE_COLUMNS)
    rep.text(LEGEND)
    env = summary.env
    rep.heading("Timing")
    rep.text(f"{env['device']}, {env['cpu_threads']} CPU threads, torch {env['torch']}, python {env['python']}; "
             f"whole evaluation {env['total_s']:.0f} s.")  # fmt: skip
    rep.table(summary.timing, TIMING_COLUMNS)
    rep.heading("Export check")
    rep.text(f"Max exported bone-length error {summary.export_max:.3g} m (must be ≤ 1e-6); max deviation of the "
             f"exported FK from the decoded output {summary.deviation_max:.3g} m.")  # fmt: skip
    rep.heading("Figures")
    for p, caption in figures:
        rep.image(p, caption)
    rep.heading("Samples")
    for p, caption in gifs:
        rep.image(p, caption, width=560)
    if not gifs:
        rep.text("no sample GIFs")
    rep.heading("Data")
    columns = ["style"] + [k for k in (data_counts[0] if data_counts else {}) if k != "style"]
    rep.table(data_counts, columns)
    rep.heading("Configuration")
    for title, cfg in configs:
        rep.heading(title, level=3)
        rep.pre(yaml.safe_dump(json.loads(json.dumps(cfg, default=str)), sort_keys=False))
    return rep.write(path)
