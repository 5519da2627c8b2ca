"""The few-shot measurement of ``reslgan add-style`` (workflow target ``results/fewshot/summary.md``).

Per style of ``fewshot.styles``: R and G are trained without it (``exclude_styles``), the style is added back
with ``add_style`` from N train-split clips of it (the BVH files the data stage read, through the same retarget
path a user's clips take), and the test split is evaluated (``evaluate.run.evaluate``, judges trained on every
style: they know the style, the model never saw it) beside the default model, which was trained with the style
from the start. Here: which clips, one add-style run with its CPU time, and the summary table.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from reslgan.common.atomic import write_text
from reslgan.data.shards import load_index
from reslgan.evaluate.aggregate import read_csv_rows
from reslgan.evaluate.report import markdown_table
from reslgan.inference.pace import WALK_ACTIONS


def choose_clips(index_path: Path, style: str, n: int, seed: int) -> list[Path]:
    """The first ``n`` of a seeded order of the train-split walks and turns of ``style`` (so 1 ⊂ 3 ⊂ 10), as BVH
    paths: the clips a user adding a walking style would give (runs only when there are too few walks)."""
    columns = load_index(Path(index_path))
    where = (columns["split"] == "train") & (columns["style"] == style)
    walks = where & np.isin(np.asarray(columns["action"]).astype(str), WALK_ACTIONS)
    if len(set(np.asarray(columns["source"])[walks])) >= n:
        where = walks
    sources = sorted(set(np.asarray(columns["source"])[where].astype(str)))
    if len(sources) < n:
        raise ValueError(f"{index_path}: style {style!r} has {len(sources)} train clips, fewer than the {n} asked for")
    order = np.random.default_rng([seed, 16]).permutation(len(sources))
    return [Path(sources[i]) for i in order[:n]]


def add_from_split(index_path: Path, model_path: Path, style: str, n_clips: int, out_path: Path, record_path: Path,
                   steps: int | None = None, seed: int = 0, threads: int | None = None,
                   lr: float | None = None) -> Path:  # fmt: skip
    """``add_style`` of ``style`` from ``n_clips`` train clips into ``model_path``; ``record_path`` (JSON) gets the
    clips, the wall and CPU seconds and the model's own scores. ``steps`` / ``lr`` None: add-style's defaults."""
    from reslgan.train import ADD_STYLE_LR, ADD_STYLE_STEPS
    from reslgan.train.add_style import add_style

    clips = choose_clips(index_path, style, n_clips, seed)
    lr = ADD_STYLE_LR if lr is None else lr
    cpu0, wall0 = time.process_time(), time.perf_counter()
    result = add_style(model_path, style, clips, out_path, steps=steps or ADD_STYLE_STEPS, seed=seed,
                       lr=lr, threads=threads)  # fmt: skip
    record = {"style": style, "clips": n_clips, "seed": seed, "lr": lr,
              "files": result.clips.files,
              "seconds_of_motion": result.clips.seconds, "windows": len(result.clips.windows),
              "steps": result.steps, "wall_s": time.perf_counter() - wall0,
              "cpu_s": time.process_time() - cpu0, "threads": threads,
              "margin": [result.margin_before, result.margin_after],
              "posture_reached": [result.posture_before, result.posture_after]}  # fmt: skip
    write_text(Path(record_path), json.dumps(record, indent=1) + "\n")
    print(result.summary())
    return Path(out_path)


SUMMARY_COLUMNS = ("style", "group", "method", "clips", "seconds_of_motion", "n", "SRA", "SRA_pose",
                   "SRA_pose_vs_trained_in", "FMD_vs_identity", "traj_end_err_m", "skating_ratio", "skating_real",
                   "skating_input", "jitter_ratio", "CRA", "add_style_wall_s", "add_style_cpu_s")  # fmt: skip


def _float(value: object) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


_MEANED = ("SRA", "SRA_pose", "SRA_pose_vs_trained_in", "FMD_vs_identity", "traj_end_err_m", "skating_ratio",
           "skating_real", "skating_input", "jitter_ratio", "CRA", "add_style_wall_s", "add_style_cpu_s")


def added_clips(method: str) -> int | None:
    """The clip count of an added-style method name (``added_N`` or ``added_N_dK``, draw K), else None."""
    return int(method.split("_")[1]) if method.startswith("added_") else None


def summary_rows(eval_dirs: Mapping[str, Path], records: Mapping[str, Mapping[str, Mapping]]) -> list[dict]:
    """One row per style x action group x method (``reslgan``: trained in; ``added_N[_dK]``: N clips, draw K; the
    baselines), then per clip count drawn more than once ``added_N_mean``: the mean over its draws (a few clips
    are a sample of the style: one draw says as much about the clips as about add-style)."""
    rows = []
    for style, eval_dir in eval_dirs.items():
        per_style = [r for r in read_csv_rows(Path(eval_dir) / "per_style.csv") if r["style"] == style]
        headline = {(r["method"], r["group"]): r for r in read_csv_rows(Path(eval_dir) / "headline.csv")}
        trained_in = {r["group"]: _float(r["SRA_pose"]) for r in per_style if r["method"] == "reslgan"}
        style_rows = []
        for r in per_style:
            method, group = r["method"], r["group"]
            head = headline.get((method, group), {})
            n_clips = added_clips(method)
            rec = records.get(style, {}).get(method, {})
            base = trained_in.get(group, math.nan)
            style_rows.append({
                "style": style, "group": group, "method": method, "clips": n_clips or "",
                "seconds_of_motion": rec.get("seconds_of_motion", ""), "n": r["n"], "SRA": _float(r["SRA"]),
                "SRA_pose": _float(r["SRA_pose"]),
                "SRA_pose_vs_trained_in": _float(r["SRA_pose"]) / base if base > 0 else math.nan,
                "FMD_vs_identity": _float(r["FMD_vs_identity"]),
                **{k: _float(head.get(k)) for k in ("traj_end_err_m", "skating_ratio", "skating_real",
                                                     "skating_input", "jitter_ratio", "CRA")},
                "add_style_wall_s": rec.get("wall_s", ""), "add_style_cpu_s": rec.get("cpu_s", ""),
            })  # fmt: skip
        draws: dict[tuple[str, int], list[dict]] = {}
        for row in style_rows:
            if row["clips"] != "":
                draws.setdefault((row["group"], row["clips"]), []).append(row)
        for (group, n_clips), same in draws.items():
            if len(same) > 1:
                style_rows.append({"style": style, "group": group, "method": f"added_{n_clips}_mean", "clips": n_clips,
                                   "seconds_of_motion": float(np.mean([_float(r["seconds_of_motion"]) for r in same])),
                                   "n": same[0]["n"],
                                   **{k: float(np.mean([_float(r[k]) for r in same])) for k in _MEANED}})  # fmt: skip
        rows += style_rows
    return rows


def write_summary(eval_dirs: Mapping[str, Path], record_paths: Sequence[Path], summary_md: Path,
                  table_csv: Path) -> None:  # fmt: skip
    """The few-shot table (markdown and CSV) of the per-style evaluations and the add-style records."""
    from reslgan.evaluate.report import csv_text

    records: dict[str, dict[str, dict]] = {}  # style -> method (the record's file name: added_N[_dK]) -> record
    for path in record_paths:
        rec = json.loads(Path(path).read_text())
        records.setdefault(rec["style"], {})[Path(path).stem] = rec
    rows = summary_rows(eval_dirs, records)
    write_text(Path(table_csv), csv_text(rows, SUMMARY_COLUMNS))
    text = ["# Few-shot styles: `reslgan add-style` against the style trained in from the start", "",
            "Per style: R and G trained without it, the style added back from N train-split clips "
            "(`added_N`; `added_N_dK`: the K-th other draw of N clips, `added_N_mean` the mean of the draws), "
            "the test split stylised and judged by classifiers trained on every style "
            "(they know the style; the model never saw it). `reslgan` is the default model, trained with the "
            "style from the start. `SRA_pose_vs_trained_in`: pose-only SRA over the trained-in model's "
            "(goal ≥ 0.8 at 3 clips). Content goals: trajectory ≤ 5 cm / 4 s, skating ≤ the larger of real "
            "and inputs', jitter ≤ 1.2 × input.", "",
            markdown_table(rows, SUMMARY_COLUMNS)]  # fmt: skip
    write_text(Path(summary_md), "\n".join(text) + "\n")
