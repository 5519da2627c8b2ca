"""The evaluation's goals (``goals.yaml``, one table) and the verdict of a method's row against them.

The same table drives the report's verdict block, the seed summary's verdict lines and the README's goal row,
so a goal is changed in one place. A goal compares one column of a method's per-group row with a fixed
threshold or with a reference from the same group (the input's or the real clips' skating, identity's FMD).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import yaml

COMPARISONS = (">=", "<=")
UNITS = ("%", "cm", "m", "x", "°", "")
_COMBINE = {"max": max, "min": min}


@dataclass(frozen=True)
class Goal:
    """One row of the goals table (see ``goals.yaml`` for the fields)."""

    key: str
    label: str
    column: str
    comparison: str
    goal: str
    unit: str
    threshold: float | None = None
    reference: Mapping | None = None


@dataclass(frozen=True)
class Verdict:
    """A goal judged on one row: the value, the threshold it was held to, and met (None: not measurable)."""

    goal: Goal
    value: float
    target: float
    met: bool | None


#: The packaged goals of the style controls (``reslgan.evaluate.controls``), shown beside their table.
CONTROL_GOALS = "control_goals.yaml"


def load_goals(path: Path | None = None, packaged: str = "goals.yaml") -> list[Goal]:
    """The goals table ``path`` (default: the packaged table ``packaged``, ``goals.yaml`` or ``CONTROL_GOALS``); a
    malformed goal is an error naming it."""
    if path is None:
        text = resources.files("reslgan.evaluate").joinpath(packaged).read_text(encoding="utf-8")
        where = f"reslgan/evaluate/{packaged}"
    else:
        text, where = Path(path).read_text(encoding="utf-8"), str(path)
    data = yaml.safe_load(text) or {}
    if not isinstance(data, dict) or not isinstance(data.get("goals"), list):
        raise ValueError(f"{where}: expected a mapping with a 'goals' list")
    goals, fields = [], set(Goal.__dataclass_fields__)
    for k, g in enumerate(data["goals"]):
        name = f"{where}: goal {k + 1} ({g.get('key', '?') if isinstance(g, dict) else repr(g)})"
        if not isinstance(g, dict):
            raise ValueError(f"{name}: expected a mapping")
        unknown = sorted(set(g) - fields)
        missing = sorted({"key", "label", "column", "comparison", "goal", "unit"} - set(g))
        if unknown or missing:
            raise ValueError(f"{name}: unknown keys {unknown}, missing keys {missing}")
        if g["comparison"] not in COMPARISONS or g["unit"] not in UNITS:
            raise ValueError(f"{name}: comparison must be one of {COMPARISONS} and unit one of {UNITS}")
        if (g.get("threshold") is None) == (g.get("reference") is None):
            raise ValueError(f"{name}: give exactly one of threshold and reference")
        ref = g.get("reference")
        if ref is not None and not (
            isinstance(ref, dict)
            and (("columns" in ref and ref.get("combine") in _COMBINE) or ("method" in ref and "column" in ref))
            and set(ref) <= {"columns", "combine", "method", "column", "factor"}
        ):
            raise ValueError(f"{name}: reference must be {{columns: [..], combine: max|min}} or {{method, column}}"
                             " (with an optional factor)")  # fmt: skip
        threshold = None if g.get("threshold") is None else float(g["threshold"])
        goals.append(Goal(**{**g, "threshold": threshold}))
    keys = [g.key for g in goals]
    if len(set(keys)) != len(keys):
        raise ValueError(f"{where}: goal keys must be unique ({keys})")
    return goals


def _number(value: object) -> float:
    try:
        out = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.nan
    return out


def target_of(goal: Goal, row: Mapping, rows: Mapping[tuple[str, str], Mapping], group: str) -> float:
    """The number ``goal`` holds ``row`` to (NaN when its reference is missing)."""
    if goal.threshold is not None:
        return goal.threshold
    ref = goal.reference or {}
    factor = float(ref.get("factor", 1.0))
    if "columns" in ref:
        values = [_number(row.get(c)) for c in ref["columns"]]
        values = [v for v in values if math.isfinite(v)]
        return factor * _COMBINE[ref["combine"]](values) if values else math.nan
    other = rows.get((str(ref["method"]), group))
    return factor * _number(other.get(ref["column"])) if other is not None else math.nan


def judge(goal: Goal, row: Mapping | None, rows: Mapping[tuple[str, str], Mapping], group: str) -> Verdict:
    """``goal`` on one method's row of ``group``; ``rows`` holds every method's rows (for method references)."""
    if row is None:
        return Verdict(goal, math.nan, math.nan, None)
    value, target = _number(row.get(goal.column)), target_of(goal, row, rows, group)
    if not (math.isfinite(value) and math.isfinite(target)):
        return Verdict(goal, value, target, None)
    return Verdict(goal, value, target, value >= target if goal.comparison == ">=" else value <= target)


def verdicts(
    goals: Sequence[Goal], rows: Mapping[tuple[str, str], Mapping], method: str, groups: Sequence[str]
) -> list[dict[str, Verdict]]:
    """Per goal, group -> verdict of ``method`` (one dict per goal, in the table's order)."""
    return [{g: judge(goal, rows.get((method, g)), rows, g) for g in groups} for goal in goals]
