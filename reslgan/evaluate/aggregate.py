"""From metric rows to tables: ``metrics.parquet``, the per method x style x action-group means, seeds.

A summary row is the mean of a metric over its rows (NaN-free), plus the classifier accuracies (SRA by
the style judge and the pose-only judge, CRA by the action judge) and FMD. Groups: ``walk+turn`` and
``run`` apart (``pace.action_group``), and ``all``. Over several training seeds, ``seed_table`` gives
each headline number's mean and a 95 % t-interval.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from scipy import stats

from reslgan.common.atomic import atomic_output
from reslgan.evaluate.actions import ACTION_CLASSES
from reslgan.evaluate.controls import HEADLINE_CONTROL_COLUMNS
from reslgan.evaluate.measure import ACTION_COUNT_COLUMNS, ROW_COLUMNS, TEXT_COLUMNS, action_column

_NOT_MEANS = (*TEXT_COLUMNS, *ACTION_COUNT_COLUMNS, "frames", "style_correct", "style_pose_correct", "action_correct")
MEAN_COLUMNS = tuple(c for c in ROW_COLUMNS if c not in _NOT_MEANS)


def cra_column(action: str) -> str:
    """The summary column of the CRA of one action class (``CRA_walk``, ``CRA_turn_left`` ...)."""
    return f"CRA_{action.replace('-', '_')}"


#: CRA per action class: the share of all the rows' windows of that action the action judge reads as it.
CRA_COLUMNS = tuple(cra_column(a) for a in ACTION_CLASSES)
SUMMARY_COLUMNS = ("method", "style", "group", "n", "SRA", "SRA_pose", "CRA", *CRA_COLUMNS, "FMD", "lean_kept",
                   *MEAN_COLUMNS)  # fmt: skip
GROUPS = ("walk+turn", "run", "all")
#: The numbers the headline table shows per method and group.
HEADLINE = ("SRA", "SRA_pose", "CRA", "FMD", "traj_end_err_m", "skating_ratio", "skating_input", "jitter",
            "jitter_input", "jitter_ratio", "contacts_kept", *CRA_COLUMNS, "lean_kept", "lean_off_deg",
            "heading_err_deg")  # fmt: skip


def finite(values: Sequence[float]) -> np.ndarray:
    arr = np.asarray([math.nan if v is None else v for v in values], dtype=np.float64)
    return arr[np.isfinite(arr)]


def mean(values: Sequence[float]) -> float:
    arr = finite(values)
    return float(arr.mean()) if arr.size else math.nan


def largest(values: Sequence[float]) -> float:
    arr = finite(values)
    return float(arr.max()) if arr.size else math.nan


def write_metrics(rows: Sequence[Mapping], path: Path) -> None:
    """metrics.parquet atomically: text columns as strings, ``frames`` int64, everything else float64."""
    arrays = {}
    for c in ROW_COLUMNS:
        values = [r.get(c) for r in rows]
        if c in TEXT_COLUMNS:
            arrays[c] = pa.array(["" if v is None else str(v) for v in values], type=pa.string())
        elif c == "frames":
            arrays[c] = pa.array([int(v) for v in values], type=pa.int64())
        else:
            arrays[c] = pa.array([math.nan if v is None else float(v) for v in values], type=pa.float64())
    with atomic_output(path) as tmp:
        pq.write_table(pa.table(arrays), tmp)


def read_metrics(path: Path) -> list[dict]:
    """The rows of a metrics.parquet as dicts."""
    return pq.read_table(path).to_pylist()


def summarise(
    rows: Sequence[Mapping], fmd: Mapping[tuple[str, str, str], float], methods: Sequence[str],
    styles: Sequence[str], neutral: str,
) -> list[dict]:  # fmt: skip
    """Means per method x style x group, and per method x group over the target styles (style ``all``).

    A method's FMD over several styles is the mean of its per-style FMDs.
    """
    out = []
    for method in methods:
        for style in [*styles, *([neutral] if method == "real" else [])]:
            for group in GROUPS:
                srows = [r for r in rows if r["method"] == method and r["style"] == style
                         and (group == "all" or r["group"] == group)]  # fmt: skip
                if srows:
                    out.append(summary_row(method, style, group, srows, fmd.get((method, style, group), math.nan)))
        for group in GROUPS:
            grows = [r for r in rows if r["method"] == method and r["style"] in styles
                     and (group == "all" or r["group"] == group)]  # fmt: skip
            if grows:
                f = mean([fmd[(method, s, group)] for s in styles if (method, s, group) in fmd])
                out.append(summary_row(method, "all", group, grows, f))
    return out


def summary_row(method: str, style: str, group: str, rows: Sequence[Mapping], fmd: float) -> dict:
    row = {"method": method, "style": style, "group": group, "n": len(rows), "FMD": fmd,
           "SRA": mean([r["style_correct"] for r in rows]), "SRA_pose": mean([r["style_pose_correct"] for r in rows]),
           "CRA": mean([r["action_correct"] for r in rows])}  # fmt: skip
    row.update(cra_by_action(rows))
    row.update({c: mean([r[c] for r in rows]) for c in MEAN_COLUMNS})
    row["lean_kept"] = lean_kept(rows)
    return row


def cra_by_action(rows: Sequence[Mapping]) -> dict[str, float]:
    """Per action class, the share of the rows' windows of that action read as it (NaN: no such window)."""
    out = {}
    for a in ACTION_CLASSES:
        n = float(np.nansum([r.get(action_column(a, "n"), math.nan) for r in rows]))
        ok = float(np.nansum([r.get(action_column(a, "ok"), math.nan) for r in rows]))
        out[cra_column(a)] = ok / n if n > 0 else math.nan
    return out


def lean_kept(rows: Sequence[Mapping]) -> float:
    """The outputs' mean lean into the curve as a share of their inputs' (over the rows whose input turns)."""
    pairs = [(r["lean_in_deg"], r["lean_out_deg"]) for r in rows
             if np.isfinite(r.get("lean_in_deg", math.nan)) and np.isfinite(r.get("lean_out_deg", math.nan))]
    if not pairs:
        return math.nan
    lean_in, lean_out = np.mean(pairs, axis=0)
    return float(lean_out / lean_in) if abs(lean_in) > 1e-9 else math.nan


def headline_rows(summary_rows: Sequence[Mapping], methods: Sequence[str]) -> list[dict]:
    """Per method and group (walk+turn, run, all): the headline numbers, with real clips' skating and jitter."""
    real = {r["group"]: r for r in summary_rows if r["method"] == "real" and r["style"] == "all"}
    out = []
    for method in methods:
        for r in summary_rows:
            if r["method"] == method and r["style"] == "all":
                ref = real.get(r["group"], {})
                styles = [s for s in summary_rows if s["method"] == method and s["group"] == r["group"]
                          and s["style"] != "all"]  # fmt: skip
                share = finite([s.get("posture_share", math.nan) for s in styles])
                cos = finite([s.get("posture_cos", math.nan) for s in styles])
                out.append({"method": method, "group": r["group"], "n": r["n"], **{k: r[k] for k in HEADLINE},
                            "skating_real": ref.get("skating_ratio", math.nan),
                            "jitter_real": ref.get("jitter", math.nan),
                            "posture_share_min": float(share.min()) if share.size else math.nan,
                            "posture_share_max": float(share.max()) if share.size else math.nan,
                            "posture_cos_min": float(cos.min()) if cos.size else math.nan})  # fmt: skip
    return out


#: Over the target styles, the smallest and largest share of the real style's posture change an output carries
#: and the worst direction (per style: ``measure.posture_figures``, averaged over the style's outputs).
POSTURE_COLUMNS = ("posture_share_min", "posture_share_max", "posture_cos_min")
HEADLINE_COLUMNS = ("method", "group", "n", *HEADLINE[:6], "skating_real", *HEADLINE[6:9], "jitter_real", *HEADLINE[9:],
                    *POSTURE_COLUMNS, *HEADLINE_CONTROL_COLUMNS)  # fmt: skip


PER_STYLE_COLUMNS = ("group", "style", "method", "n", "SRA", "SRA_pose", "FMD", "FMD_vs_identity", "posture_share",
                     "posture_cos", "posture_top_m", "posture_top_real_m", "dynamics_share",
                     "dynamics_cos")  # fmt: skip


def per_style_rows(summary_rows: Sequence[Mapping], methods: Sequence[str]) -> list[dict]:
    """Per action group x target style x method: SRA, pose-only SRA, FMD and FMD as a share of identity's.

    Why per style: the overall SRA hides a style that is barely transferred (a mean of 0.8 can be five styles
    at 1.0 and one at 0), and FMD per style says whether the outputs moved towards that style's real clips.
    """
    by = {(r["method"], r["style"], r["group"]): r for r in summary_rows}
    styles = list(dict.fromkeys(r["style"] for r in summary_rows if r["style"] != "all" and r["method"] != "real"))
    out = []
    for group in GROUPS:
        for style in styles:
            ident = by.get(("identity", style, group), {}).get("FMD", math.nan)
            for method in methods:
                r = by.get((method, style, group))
                if r is None:
                    continue
                ratio = r["FMD"] / ident if ident and np.isfinite(ident) else math.nan
                out.append({"group": group, "style": style, "method": method, "n": r["n"], "SRA": r["SRA"],
                            "SRA_pose": r["SRA_pose"], "FMD": r["FMD"], "FMD_vs_identity": ratio,
                            **{c: r.get(c, math.nan) for c in PER_STYLE_COLUMNS[8:]}})  # fmt: skip
    return out


STRENGTH_COLUMNS = ("strength", "group", "n", "SRA", "SRA_pose", "CRA", "jitter_ratio", "skating_ratio",
                    "skating_input", "traj_end_err_m", "posture_share")  # fmt: skip


def strength_rows(strength: float, rows: Sequence[Mapping]) -> list[dict]:
    """One strength's rows of the strength curve: the means of ``STRENGTH_COLUMNS`` per action group."""
    out = []
    for group in GROUPS:
        g = [r for r in rows if group == "all" or r["group"] == group]
        if g:
            out.append({"strength": strength, "group": group, "n": len(g), "SRA": mean([r["style_correct"] for r in g]),
                        "SRA_pose": mean([r["style_pose_correct"] for r in g]),
                        "CRA": mean([r["action_correct"] for r in g]),
                        **{c: mean([r[c] for r in g]) for c in STRENGTH_COLUMNS[6:]}})  # fmt: skip
    return out


PACE_COLUMNS = ("style", "pace", "n", "SRA", "SRA_pose", "path_err_m", "path_err_max_m", "order_kept", "skating_ratio",
                "jitter_ratio")  # fmt: skip


def pace_row(style: str, factor: float, rows: Sequence[Mapping]) -> dict:
    """One style's row of the pace table (the full model with ``--pace style``, walks and turns)."""
    return {"style": style, "pace": factor, "n": len(rows), "SRA": mean([r["style_correct"] for r in rows]),
            "SRA_pose": mean([r["style_pose_correct"] for r in rows]),
            "path_err_m": mean([r["path_err_m"] for r in rows]),
            "path_err_max_m": largest([r["path_err_m"] for r in rows]),
            "order_kept": mean([r["order_kept"] for r in rows]),
            "skating_ratio": mean([r["skating_ratio"] for r in rows]),
            "jitter_ratio": mean([r["jitter_ratio"] for r in rows])}  # fmt: skip


def seed_table(per_seed: Mapping[int, Sequence[Mapping]], confidence: float = 0.95) -> list[dict]:
    """Mean and ``confidence`` t-interval half-width over seeds of every headline number, per method and group.

    ``per_seed`` maps a training seed to its ``headline_rows``. With one seed the interval is NaN.
    """
    keys = sorted({(r["method"], r["group"]) for rows in per_seed.values() for r in rows},
                  key=lambda k: (k[0], GROUPS.index(k[1]) if k[1] in GROUPS else 9))  # fmt: skip
    out = []
    for method, group in keys:
        row: dict = {"method": method, "group": group, "seeds": len(per_seed)}
        for col in HEADLINE_COLUMNS[3:]:
            # .get: a seed evaluated before a column existed (e.g. contacts_kept) gives n/a, not an error
            values = finite([r.get(col) for rows in per_seed.values() for r in rows
                             if r["method"] == method and r["group"] == group])  # fmt: skip
            row[col] = float(values.mean()) if values.size else math.nan
            if values.size >= 2:
                half = stats.t.ppf(0.5 + confidence / 2, values.size - 1) * values.std(ddof=1) / math.sqrt(values.size)
                row[f"{col}_ci95"] = float(half)
            else:
                row[f"{col}_ci95"] = math.nan
        out.append(row)
    return out


def read_headline(eval_dir: Path) -> list[dict]:
    """``headline.csv`` of an evaluation folder as rows (numbers as floats)."""
    import csv

    path = Path(eval_dir) / "headline.csv"
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        raise ValueError(f"{path}: no rows")
    text = ("method", "group")
    return [{k: (v if k in text else (float(v) if v != "" else math.nan)) for k, v in r.items()} for r in rows]


#: The per-style goals over seeds: every style's mean SRA and pose-only SRA, and no style's pose-only
#: SRA below the mean-offset baseline's.
PER_STYLE_GOALS = {"SRA": 0.80, "SRA_pose": 0.70}
SEED_STYLE_COLUMNS = ("style", "method", "seeds", "SRA", "SRA_pose", "FMD_vs_identity", "SRA_seeds", "SRA_pose_seeds",
                      "verdict")  # fmt: skip


def read_csv_rows(path: Path) -> list[dict]:
    """A CSV the evaluation wrote, numbers as floats where they parse."""
    import csv

    def num(v: str) -> object:
        try:
            return float(v)
        except ValueError:
            return v

    with open(path, newline="") as fh:
        return [{k: num(v) for k, v in r.items()} for r in csv.DictReader(fh)]


def seed_style_rows(per_seed: Mapping[int, Sequence[Mapping]], group: str = "walk+turn",
                    baseline: str = "offset") -> list[dict]:  # fmt: skip
    """Per style x method over seeds (``per_style.csv`` of each seed, one action group): the means, each seed's
    value, and for the default model the per-style verdict (``PER_STYLE_GOALS``, and not below ``baseline``'s
    pose-only SRA)."""
    keys = list(dict.fromkeys((r["style"], r["method"]) for rows in per_seed.values() for r in rows
                              if r["group"] == group))  # fmt: skip
    out = []
    for style, method in keys:
        vals = {c: [r[c] for rows in per_seed.values() for r in rows
                    if r["group"] == group and r["style"] == style and r["method"] == method]
                for c in ("SRA", "SRA_pose", "FMD_vs_identity")}  # fmt: skip
        out.append({"style": style, "method": method, "seeds": len(vals["SRA"]),
                    **{c: mean(v) for c, v in vals.items()},
                    "SRA_seeds": " / ".join(f"{v:.2f}" for v in vals["SRA"]),
                    "SRA_pose_seeds": " / ".join(f"{v:.2f}" for v in vals["SRA_pose"]), "verdict": ""})  # fmt: skip
    base = {r["style"]: r for r in out if r["method"] == baseline}
    for r in out:
        if r["method"] != "reslgan":
            continue
        misses = [f"{c} < {g:.2f}" for c, g in PER_STYLE_GOALS.items() if not r[c] >= g]
        b = base.get(r["style"])
        if b is not None and not r["SRA_pose"] >= b["SRA_pose"]:
            misses.append(f"pose-only below {baseline} ({b['SRA_pose']:.2f})")
        r["verdict"] = "met" if not misses else "not met: " + ", ".join(misses)
    return out
