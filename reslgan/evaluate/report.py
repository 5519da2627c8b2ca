"""Tables (Markdown, CSV, HTML cells) and the one-file HTML report of an evaluation run.

The report is rendered from a Jinja2 template (``templates/report.html.j2``) in the order a person reads it:
the verdict against the goals table (``goals.yaml``), the motion itself (input beside output for one walk, a
canvas player of the joint positions), per-style bars and the content figures, then the tables rounded with
units (wide ones folded), and the judges' accuracy last. It is self-contained: figures and GIFs are data
URIs and the player's positions are inline JSON, so the page can be mailed or archived without its folder.
Sections other stages add (a per-style table, a strength curve ...) come in as data (``ExtraTable``,
figures), so a new section needs no template change.
"""

from __future__ import annotations

import base64
import csv
import io
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import jinja2
import numpy as np
import yaml

from reslgan.common.atomic import write_text
from reslgan.evaluate import goals as goals_table
from reslgan.evaluate.actions import ACTION_CLASSES
from reslgan.evaluate.aggregate import HEADLINE_COLUMNS, PACE_COLUMNS, POSTURE_COLUMNS, STRENGTH_COLUMNS
from reslgan.evaluate.aggregate import PER_STYLE_COLUMNS as STYLE_TABLE_COLUMNS
from reslgan.evaluate.controls import CONTROL_COLUMNS, HEADLINE_CONTROL_COLUMNS, MIX
from reslgan.mocap.skeleton import CANONICAL

_MIME = {".png": "image/png", ".gif": "image/gif", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}
#: The model the verdict speaks for, and the action groups it is given for.
DEFAULT_METHOD = "reslgan"
VERDICT_GROUPS = ("walk+turn", "run")
#: Joints whose contact the player marks: the contact columns (LeftFoot, LeftToeBase, RightFoot, RightToeBase).
CONTACT_JOINTS = ("LeftFoot", "LeftToeBase", "RightFoot", "RightToeBase")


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


def data_uri(path: Path) -> str:
    """The file as a ``data:`` URI (PNG, GIF or JPEG)."""
    path = Path(path)
    mime = _MIME.get(path.suffix.lower())
    if mime is None:
        raise ValueError(f"{path}: cannot embed files of type {path.suffix!r} in the report")
    return f"data:{mime};base64," + base64.b64encode(path.read_bytes()).decode("ascii")


# ------------------------------------------------------------------------------ numbers with units

#: How a column is shown: (header, unit). Units: "%" a share (× 100), "cm" metres (× 100), "m" metres, "x" a
#: ratio, "" or another unit shown after the number. Columns not listed show their own name, numbers to 3 digits.
COLUMN_UNITS: dict[str, tuple[str, str]] = {
    "SRA": ("SRA", "%"), "SRA_pose": ("SRA, pose only", "%"), "CRA": ("CRA", "%"), "FMD": ("FMD", ""),
    "traj_err_m": ("path error", "cm"), "traj_end_err_m": ("path end error / 4 s", "cm"),
    "fwd_vel_err": ("fwd vel. error", "m/s"), "side_vel_err": ("side vel. error", "m/s"),
    "turn_vel_err": ("turn vel. error", "rad/s"), "joint_vel_err": ("joint vel. error", "m/s"),
    "jitter": ("jitter", "m/s²"), "jitter_input": ("jitter, input", "m/s²"), "jitter_real": ("jitter, real", "m/s²"),
    "jitter_ratio": ("jitter / input's", "x"), "skating_ratio": ("skating", "%"),
    "skating_before_fix": ("skating before fix", "%"), "skating_input": ("skating, input", "%"),
    "skating_real": ("skating, real", "%"), "contacts_kept": ("contacts kept", "%"),
    "slide_speed_mps": ("slide speed", "m/s"),
    "raw_bone_err_max": ("bone err. raw, max", "m"), "raw_bone_err_mean": ("bone err. raw, mean", "m"),
    "export_bone_err_max": ("bone err. exported", "m"), "export_dev_max_m": ("export deviation", "m"),
    "spectral_dist": ("spectral dist.", "m"), "gram_dist": ("Gram dist.", ""), "ms": ("time", "ms"),
    "ms_per_clip": ("time per clip", "ms"), "frames_per_s": ("frames/s", ""), "accuracy": ("accuracy", "%"),
    "FMD_vs_identity": ("FMD / identity's", "%"), "path_err_m": ("path error (arc length)", "cm"),
    "path_err_max_m": ("path error, max", "cm"), "order_kept": ("touch-down order kept", "%"), "pace": ("pace", "x"),
    "CRA_walk": ("CRA walk", "%"), "CRA_turn_left": ("CRA turn left", "%"), "CRA_turn_right": ("CRA turn right", "%"),
    "CRA_run": ("CRA run", "%"), "lean_kept": ("lean into curve kept", "x"), "lean_in_deg": ("lean, input", "°"),
    "lean_out_deg": ("lean, output", "°"), "lean_off_deg": ("lean off input's", "°"),
    "heading_err_deg": ("heading off input's", "°"), "posture_share": ("posture / real", "x"),
    "posture_cos": ("posture cos", ""), "posture_top_m": ("top joint", "cm"), "posture_top_real_m": ("real", "cm"),
    "posture_share_min": ("posture / real, least", "x"), "posture_share_max": ("posture / real, most", "x"),
    "posture_cos_min": ("posture cos, worst", ""), "control": ("control", ""),
    "dynamics_share": ("dynamics / real", "x"), "dynamics_cos": ("dynamics cos", ""),
    "posture_kept": ("posture kept", "x"), "dynamics_kept": ("dynamics kept", "x"),
    "fixed_dynamics_kept": ("dynamics kept, after the foot fix", "x"),
    "legs_m": ("legs moved (to hips)", "cm"), "upper_kept": ("upper body kept", "x"), "mix_read": ("mix read", "%"),
    "posture0_posture": ("--posture-strength 0: posture", "x"),
    "posture0_dynamics": ("--posture-strength 0: dynamics", "x"),
    "dynamics0_dynamics": ("--dynamics-strength 0: dynamics", "x"),
    "dynamics0_posture": ("--dynamics-strength 0: posture", "x"), "upper_legs_m": ("--parts upper: legs", "cm"),
    "half_posture": ("--strength 0.5: posture", "x"),
}  # fmt: skip


def significant(value: float, digits: int = 3) -> str:
    """``value`` to ``digits`` significant figures without exponent between 1e-4 and 1e5 (e.g. 1751, 0.335)."""
    if value == 0:
        return "0"
    if abs(value) >= 10 ** (digits - 1) and abs(value) < 1e5:
        return f"{value:.0f}"
    return f"{value:.{digits}g}".replace("e-0", "e-").replace("e+0", "e+")


def quantity(value: object, unit: str = "") -> str:
    """A number as a person reads it: shares as %, metres as cm where asked, 3 significant figures, NaN as n/a."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | float | np.integer | np.floating):
        return "" if value is None else str(value)
    if isinstance(value, int | np.integer):
        return str(int(value))
    v = float(value)
    if math.isnan(v):
        return "n/a"
    if unit == "%":
        return f"{100 * v:.1f} %" if abs(100 * v) < 100 else f"{100 * v:.0f} %"
    if unit == "cm":
        return f"{significant(100 * v)} cm"
    if unit == "x":
        return f"{significant(v)} ×"
    if unit == "°":
        return f"{significant(v)}°"
    if not unit and abs(v) < 0.01:  # a cosine near 0: three decimals say it, more digits only noise
        return f"{v:.3f}"
    return significant(v) + (f" {unit}" if unit else "")


@dataclass
class Table:
    """A table as the template shows it: headers and formatted cells (numbers right-aligned)."""

    title: str
    headers: list[str]
    cells: list[list[str]]
    note: str = ""
    folded: bool = False

    @property
    def wide(self) -> bool:
        return len(self.headers) > 9


def table(title: str, rows: Sequence[Mapping[str, object]], columns: Sequence[str], *, note: str = "",
          folded: bool | None = None) -> Table:  # fmt: skip
    """Rows shown with units (``COLUMN_UNITS``); wide tables are folded unless ``folded`` says otherwise."""
    headers, units = [], []
    for c in columns:
        label, unit = COLUMN_UNITS.get(c, (c, ""))
        units.append(unit)
        shown = {"%": "%", "x": "×", "": ""}.get(unit, unit)
        headers.append(f"{label} ({shown})" if shown and unit != "x" else label)
    cells = [[quantity(r.get(c), u) for c, u in zip(columns, units, strict=True)] for r in rows]
    out = Table(title, headers, cells, note)
    out.folded = out.wide if folded is None else folded
    return out


# ------------------------------------------------------------------------------ the evaluation's summary and page

#: Columns of the per-method (× action group) and per-method × style tables.
OVERVIEW_COLUMNS = (
    "method", "group", "n", "SRA", "SRA_pose", "CRA", "CRA_walk", "CRA_turn_left", "CRA_turn_right", "CRA_run",
    "lean_in_deg", "lean_out_deg", "lean_kept", "lean_off_deg", "heading_err_deg", "FMD", "spectral_dist", "gram_dist",
    "traj_err_m",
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
    "CRA: share of the outputs' windows whose action the action classifier (pose only: the root is the input's)",
    "reads as the input's window shows it (walk, turn left, turn right, run ...); CRA walk / turn left / turn right /",
    "run: the same over that action's windows only. lean: the trunk's mean lean into the curve (degrees) on the",
    "input's turning frames, of the input and the output; lean into curve kept: output's / input's; lean off",
    "input's: the mean |output's - input's|; heading off input's: where the pelvis and the chest face against the",
    "input's (degrees).",
    "FMD: Fréchet distance between style-classifier features of output windows and of real train windows of the",
    "target style and action group (a method's FMD: mean over styles).",
    "spectral_dist: L1 between key-joint Fourier magnitudes of the output and of the style's exemplars (m).",
    "gram_dist: relative Gram-matrix distance of refine-net activations to the exemplars'.",
    "Content errors are against the neutral input, on the exported motion: traj_err_m is the mean distance between",
    "the root paths and traj_end_err_m the end-point displacement, per 4-s window.",
    "jitter: mean joint acceleration (m/s²); jitter_ratio: output / input.",
    "skating_ratio: share of frames where a toe within 5 cm of its floor moves faster than 0.5 m/s, on the exported",
    "motion (after the foot fix); skating_before_fix: before it; skating_input: the input's.",
    "contacts_kept: share of the input's planted-foot frames where the output's foot is planted too (a foot",
    "that hovers where the input's stands does not skate, so skating alone cannot see it).",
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
    controls: list[dict] = field(default_factory=list)  # ``controls.control_rows``: what each style control keeps


@dataclass
class MotionSample:
    """One input clip and its outputs per target style (world positions, metres), for the report's player."""

    clip: str
    method: str
    fps: float
    input: np.ndarray  # (T, 21, 3)
    contacts: np.ndarray  # (T, 4) the input's: LeftFoot, LeftToeBase, RightFoot, RightToeBase
    outputs: dict[str, np.ndarray] = field(default_factory=dict)  # style -> (T, 21, 3)

    def player_data(self, max_fps: float = 30.0, max_seconds: float = 12.0) -> dict:
        """Plain data for the page's player: positions in integer millimetres, at most ``max_fps``."""
        step = max(1, round(self.fps / max_fps))
        n = min(len(self.input), int(round(max_seconds * self.fps)))

        def mm(p: np.ndarray) -> list[int]:
            return np.rint(np.asarray(p, np.float64)[:n:step] * 1000.0).astype(np.int64).reshape(-1).tolist()

        return {"clip": self.clip, "method": self.method, "fps": self.fps / step, "joints": len(CANONICAL.names),
                "parents": [int(p) for p in CANONICAL.parents], "names": list(CANONICAL.names),
                "left": [j for j, name in enumerate(CANONICAL.names) if name.startswith("Left")],
                "contact_joints": [CANONICAL.index(j) for j in CONTACT_JOINTS],
                "contacts": (np.asarray(self.contacts)[:n:step] > 0.5).astype(np.int64).tolist(),
                "input": mm(self.input), "outputs": {s: mm(p) for s, p in self.outputs.items()}}  # fmt: skip


@dataclass
class ExtraTable:
    """A section added by another stage: rows and the columns to show (units from ``COLUMN_UNITS``)."""

    title: str
    rows: Sequence[Mapping[str, object]]
    columns: Sequence[str]
    note: str = ""


def _seeds_text(seeds: Sequence[int] | None) -> str:
    return f"; an ensemble of {len(seeds)} classifiers, seeds {', '.join(map(str, seeds))}" if seeds else ""


def accuracy_lines(summary: EvaluationSummary) -> tuple[list[str], list[str]]:
    """Markdown lines about the classifiers, and the warnings to show loudly."""
    lines, warnings = [], []
    for label, acc in summary.accuracy.items():
        if acc["n"] == 0:
            lines.append(f"- {label} classifier: the test split has no windows; accuracy not measured")
            warnings.append(f"the {label} classifier could not be tested (no real test windows)")
            continue
        lines.append(f"- {label} classifier: **{acc['accuracy']:.1%}** window accuracy, {acc['balanced_accuracy']:.1%} "
                     f"balanced, on {acc['n']} real test windows ({len(acc['classes'])} classes"
                     f"{_seeds_text(acc.get('seeds'))})")  # fmt: skip
        shown = [c for c in ACTION_CLASSES if label == "action" and c in acc["per_class"]]
        if shown:
            lines.append("  - per class: " + ", ".join(f"{c} {acc['per_class'][c]['accuracy']:.1%} "
                                                    f"({acc['per_class'][c]['n']})" for c in shown))  # fmt: skip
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


def group_rows(summary_rows: Sequence[Mapping], headline: Sequence[Mapping]) -> dict[tuple[str, str], dict]:
    """(method, group) -> that method's summary row over the target styles, with its headline row over it."""
    out: dict[tuple[str, str], dict] = {}
    for r in summary_rows:
        if r["style"] == "all":
            out[(str(r["method"]), str(r["group"]))] = dict(r)
    for r in headline:
        out.setdefault((str(r["method"]), str(r["group"])), {}).update(r)
    return out


def verdict_method(methods: Sequence[str]) -> str | None:
    """The model the verdict speaks for: ``reslgan``, else the first evaluated method (None: no methods)."""
    return DEFAULT_METHOD if DEFAULT_METHOD in methods else (methods[0] if methods else None)


@dataclass
class VerdictLine:
    label: str
    goal: str
    cells: list[tuple[str, str]]  # per group: (value, "met" | "not met" | "n/a")


def verdict_lines(rows: Mapping[tuple[str, str], Mapping], method: str, groups: Sequence[str] = VERDICT_GROUPS,
                  goals: Sequence[goals_table.Goal] | None = None) -> list[VerdictLine]:  # fmt: skip
    """One line per goal of the goals table: ``method``'s value per group, and whether it meets the goal."""
    goals = goals_table.load_goals() if goals is None else goals
    out = []
    for goal, per_group in zip(goals, goals_table.verdicts(goals, rows, method, groups), strict=True):
        cells = []
        for g in groups:
            v = per_group[g]
            state = "n/a" if v.met is None else ("met" if v.met else "not met")
            shown = quantity(v.value, goal.unit)
            if goal.reference is not None and math.isfinite(v.target):
                shown += f" (goal {quantity(v.target, goal.unit)})"
            cells.append((shown, state))
        out.append(VerdictLine(goal.label, goal.goal, cells))
    return out


CONTROL_GOAL_COLUMNS = ("control goal", "target", "value", "met")


def control_goal_rows(rows: Mapping[tuple[str, str], Mapping], method: str | None) -> list[dict]:
    """One row per goal of the style controls (``goals.CONTROL_GOALS``) on the walks and turns: value, met."""
    if method is None:
        return []
    lines = verdict_lines(rows, method, ("walk+turn",), goals_table.load_goals(packaged=goals_table.CONTROL_GOALS))
    return [{"control goal": line.label, "target": line.goal, "value": line.cells[0][0],
             "met": {"met": "✓ met", "not met": "✗ not met"}.get(line.cells[0][1], line.cells[0][1])}
            for line in lines]  # fmt: skip


def verdict_sentence(lines: Sequence[VerdictLine], method: str, groups: Sequence[str] = VERDICT_GROUPS) -> str:
    """"reslgan meets 6 of 8 measured goals on walk+turn and 5 of 8 on run; not met: ..." (``verdict_lines``)."""
    parts, missed = [], []
    for k, g in enumerate(groups):
        measured = [line.cells[k][1] for line in lines if line.cells[k][1] != "n/a"]
        parts.append(f"{sum(s == 'met' for s in measured)} of {len(measured)}" + (" measured goals" if not k else "")
                     + f" on {g}")  # fmt: skip
        missed += [f"{line.label} ({g})" for line in lines if line.cells[k][1] == "not met"]
    text = f"{method} meets " + " and ".join(parts)
    return text + (f"; not met: {', '.join(missed)}." if missed else "; every measured goal is met.")


def verdict_markdown(rows: Mapping[tuple[str, str], Mapping], methods: Sequence[str], what: str) -> list[str]:
    """Markdown lines of the verdict (heading, sentence, one table row per goal); none without a method."""
    method = verdict_method(list(dict.fromkeys(methods)))
    if method is None or not any(m == method for m, _ in rows):
        return []
    lines = verdict_lines(rows, method)
    table_rows = [{"goal": line.label, "target": line.goal,
                   **{g: f"{v} ({s})" for g, (v, s) in zip(VERDICT_GROUPS, line.cells, strict=True)}}
                  for line in lines]  # fmt: skip
    return [f"## Verdict: {method} ({what}; goals: reslgan/evaluate/goals.yaml)", "", verdict_sentence(lines, method),
            "", markdown_table(table_rows, ["goal", "target", *VERDICT_GROUPS]), ""]  # fmt: skip


def summary_markdown(summary: EvaluationSummary) -> str:
    """summary.md: the verdict and the classifier accuracies first (with the warning), then the tables."""
    acc_lines, warnings = accuracy_lines(summary)
    env = summary.env
    out = ["# reslgan evaluation summary", ""]
    out += [f"> **WARNING: {w}**" for w in warnings] + ([""] if warnings else [])
    out += verdict_markdown(group_rows(summary.rows, summary.headline), summary.methods, "this run")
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
        out += ["", "## `--pace style` (walks and turns, stylised, then played at the style's pace)", ""]
        out.append(markdown_table(summary.pace, PACE_COLUMNS))
    if summary.controls:
        out += ["", "## Style controls (walks and turns: what each keeps of the full model's change)", ""]
        out.append(markdown_table(summary.controls, CONTROL_COLUMNS))
        goals = control_goal_rows(group_rows(summary.rows, summary.headline), verdict_method(summary.methods))
        if goals:
            out += ["", markdown_table(goals, CONTROL_GOAL_COLUMNS)]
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


#: Figures the report shows up front (per-style bars, then the content figures, Fig. 8); by file-name prefix.
_STYLE_FIGURES = ("style_bars", "style_posture", "turn_")
_CONTENT_FIGURES = ("fig8_",)


def _template() -> jinja2.Template:
    env = jinja2.Environment(loader=jinja2.PackageLoader("reslgan.evaluate", "templates"),
                             autoescape=jinja2.select_autoescape(["html", "j2"]), undefined=jinja2.StrictUndefined,
                             trim_blocks=True, lstrip_blocks=True)  # fmt: skip
    return env.get_template("report.html.j2")


def render_report(
    summary: EvaluationSummary,
    *,
    figures: Sequence[tuple[Path, str]],
    gifs: Sequence[tuple[Path, str]],
    data_counts: Sequence[Mapping[str, object]],
    configs: Sequence[tuple[str, object]],
    motion: MotionSample | None = None,
    extra_tables: Sequence[ExtraTable] = (),
    extra_figures: Sequence[tuple[Path, str]] = (),
    title: str = "reslgan evaluation",
) -> str:
    """The report page as a string (see the module docstring for its order)."""
    acc_lines, warnings = accuracy_lines(summary)
    method = verdict_method(summary.methods)
    rows = group_rows(summary.rows, summary.headline)
    lines = verdict_lines(rows, method) if method is not None and summary.headline else []
    control_goals = control_goal_rows(rows, method) if summary.controls else []

    def image(p: Path, caption: str) -> dict:
        return {"src": data_uri(Path(p)), "caption": caption}

    def starts(p: Path, prefixes: Sequence[str]) -> bool:
        return Path(p).name.startswith(tuple(prefixes))

    style_figs = [image(p, c) for p, c in figures if starts(p, _STYLE_FIGURES)]
    content_figs = [image(p, c) for p, c in figures if starts(p, _CONTENT_FIGURES)]
    other_figs = [image(p, c) for p, c in figures if not starts(p, (*_STYLE_FIGURES, *_CONTENT_FIGURES))]
    env = summary.env
    tables = [
        table("Headline", summary.headline,
              [c for c in HEADLINE_COLUMNS if c not in (*POSTURE_COLUMNS, *HEADLINE_CONTROL_COLUMNS)], folded=False,
              note="Means over target styles and clips, walks and turns apart from runs; skating and jitter of the "
                   "output beside its input's and real clips'. The posture change per style: the next table."),
        table("Per method and action group", [r for r in summary.rows if r["style"] == "all"], OVERVIEW_COLUMNS),
        table("Per style, walks and turns", [r for r in summary.per_style if r["group"] == "walk+turn"],
              STYLE_TABLE_COLUMNS[1:], folded=False,
              note="Every style on its own: an overall SRA can hide one style that is barely transferred. "
                   "FMD_vs_identity: the outputs' FMD to the style's real clips as a share of the input's. Posture "
                   "change: the output's mean pose change from its input projected on the real style's mean change "
                   "from neutral (1 = all of it), its direction (cosine), and the move of the joint the real style "
                   "moves most, output beside real."),
        table("Style strength", summary.strength, STRENGTH_COLUMNS,
              note="The default model at reslgan stylize --strength S: 0 is the input, 1 the model; style against "
                   "content (jitter, skating, CRA)."),
        table("--pace style", summary.pace, PACE_COLUMNS,
              note="Walks and turns stylised at their own pace, then time-warped as a whole to the style's "
                   "walking pace: path error after arc-length alignment, and the share of clips whose foot "
                   "touch-downs keep their order."),
        table("Style controls", summary.controls, CONTROL_COLUMNS,
              note="Walks and turns into every style with each control, against the full model's output: each "
                   "joint's mean rotation change (posture) and the rest (dynamics) projected on the full model's "
                   "(1 = all of it), before the foot fix and after it (its re-solve of the legs, which keeps the "
                   "planted feet, moves of its own), the legs' move relative to the hips, the upper body's change "
                   "kept, and the share of "
                   f"windows of --mix {','.join(f'{s}:0.5' for s in MIX)} the style judge reads as one of them."),
        table("Style controls: goals", control_goals, CONTROL_GOAL_COLUMNS, folded=False,
              note="The controls' goals (reslgan/evaluate/control_goals.yaml), walks and turns."),
        table("Per method × style", [r for r in summary.rows if r["style"] != "all" and r["group"] == "all"],
              PER_STYLE_COLUMNS),
        *(table(t.title, t.rows, t.columns, note=t.note) for t in extra_tables),
        table("Timing", summary.timing, TIMING_COLUMNS,
              note=f"{env['device']}, {env['cpu_threads']} CPU threads, torch {env['torch']}, python "
                   f"{env.get('python', '?')}; whole evaluation {env.get('total_s', math.nan):.0f} s."),
    ]  # fmt: skip
    tables = [t for t in tables if t.cells]  # a section with nothing measured (no full model, say) is left out
    columns = ["style"] + [k for k in (data_counts[0] if data_counts else {}) if k != "style"]
    return _template().render(
        title=title, summary=summary, warnings=warnings, method=method, groups=VERDICT_GROUPS, verdict=lines,
        sentence=verdict_sentence(lines, method) if lines else "", acc_lines=[a.strip().lstrip("- ").replace("**", "")
                                                                              for a in acc_lines],
        motion=_script_json(motion.player_data()) if motion is not None else None,
        motion_info=motion, gifs=[image(p, c) for p, c in gifs], style_figs=style_figs, content_figs=content_figs,
        extra_figs=[image(p, c) for p, c in extra_figures], other_figs=other_figs, tables=tables,
        export=f"Max exported bone-length error {summary.export_max:.3g} m (must be ≤ 1e-6); max deviation of the "
               f"exported FK from the decoded output {summary.deviation_max:.3g} m.",
        legend=LEGEND, data=table("Data", data_counts, columns, folded=True),
        configs=[(t, yaml.safe_dump(json.loads(json.dumps(c, default=str)), sort_keys=False)) for t, c in configs],
        judges=table("Judges per class (real test windows)", per_class_rows(summary.accuracy),
                     ("classifier", "class", "test_windows", "accuracy"), folded=False),
    )  # fmt: skip


def _script_json(data: object) -> str:
    """JSON safe inside a ``<script>`` element (no ``</`` can close it early)."""
    return json.dumps(data, separators=(",", ":")).replace("</", "<\\/")


def write_report(
    path: Path,
    summary: EvaluationSummary,
    *,
    figures: Sequence[tuple[Path, str]],
    gifs: Sequence[tuple[Path, str]],
    data_counts: Sequence[Mapping[str, object]],
    configs: Sequence[tuple[str, object]],
    motion: MotionSample | None = None,
    extra_tables: Sequence[ExtraTable] = (),
    extra_figures: Sequence[tuple[Path, str]] = (),
) -> Path:
    """report.html, atomically (``render_report``); ``extra_*``: sections other stages add, shown after Fig. 8."""
    page = render_report(summary, figures=figures, gifs=gifs, data_counts=data_counts, configs=configs, motion=motion,
                         extra_tables=extra_tables, extra_figures=extra_figures)  # fmt: skip
    write_text(path, page)
    return Path(path)
