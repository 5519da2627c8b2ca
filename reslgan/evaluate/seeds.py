"""The headline over training seeds (rule ``seeds_summary``, target ``results/seeds/summary.md``): each seed's
evaluation read back, mean and 95 % interval per number, the verdict on the means, per style, and how much the
seed matters. Why its own module: it needs both the aggregation (``aggregate``) and the report's tables and
verdict (``report``), which must not import each other.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from reslgan.common.atomic import write_text
from reslgan.evaluate.aggregate import (
    HEADLINE_COLUMNS,
    PER_STYLE_GOALS,
    SEED_STYLE_COLUMNS,
    read_csv_rows,
    read_headline,
    seed_style_rows,
    seed_table,
)
from reslgan.evaluate.report import csv_text, markdown_table, verdict_markdown


def write_seed_summary(eval_dirs: Sequence[Path], seeds: Sequence[int], summary_md: Path, table_csv: Path) -> None:
    """The headline numbers of several training seeds' evaluations: mean and 95 % interval, as Markdown and CSV."""
    if len(eval_dirs) != len(seeds):
        raise ValueError(f"{len(eval_dirs)} evaluation folders for {len(seeds)} seeds")
    rows = seed_table({int(s): read_headline(Path(d)) for s, d in zip(seeds, eval_dirs, strict=True)})
    columns = ["method", "group", "seeds", *(c for k in HEADLINE_COLUMNS[3:] for c in (k, f"{k}_ci95"))]
    write_text(table_csv, csv_text(rows, columns))
    shown = [{"method": r["method"], "group": r["group"], "seeds": r["seeds"],
              **{k: _with_interval(r[k], r[f"{k}_ci95"]) for k in HEADLINE_COLUMNS[3:]}} for r in rows]  # fmt: skip
    text = [f"# Headline over training seeds {', '.join(str(s) for s in seeds)}", "",
            "Mean ± half-width of the 95 % t-interval over the seeds' evaluations (same data split, same inputs; "
            "each seed retrains the refine net and every GAN variant; the same judges grade every seed).", "",
            markdown_table(shown, ["method", "group", "seeds", *HEADLINE_COLUMNS[3:]]),
            *verdict_markdown({(r["method"], r["group"]): r for r in rows}, [r["method"] for r in rows],
                              "means over the seeds")]  # fmt: skip
    per_style = {int(s): read_csv_rows(Path(d) / "per_style.csv") for s, d in zip(seeds, eval_dirs, strict=True)
                 if (Path(d) / "per_style.csv").is_file()}  # fmt: skip
    if per_style:
        style_rows = seed_style_rows(per_style)
        text += ["", "## Per style, walks and turns (means over the seeds; then each seed's value)", "",
                 f"Goals per style for reslgan: SRA ≥ {PER_STYLE_GOALS['SRA']:.2f}, pose-only SRA ≥ "
                 f"{PER_STYLE_GOALS['SRA_pose']:.2f} and not below the mean-offset baseline's (offset). "
                 "FMD_vs_identity: FMD to the style's real clips as a share of the input's.", "",
                 markdown_table(style_rows, SEED_STYLE_COLUMNS)]  # fmt: skip
    spread = [r for r in rows if r["method"] == "reslgan" and r["group"] == "walk+turn"]
    if spread and len(seeds) > 1:
        per_seed = {int(s): {r["method"] + r["group"]: r for r in read_headline(Path(d))}
                    for s, d in zip(seeds, eval_dirs, strict=True)}  # fmt: skip
        lines = []
        for col in ("SRA", "SRA_pose"):
            values = [per_seed[int(s)]["reslganwalk+turn"][col] for s in seeds]
            worst = max(abs(v - spread[0][col]) for v in values)
            within = "within" if worst <= 0.05 + 1e-9 else "outside"
            lines.append(f"- {col}: per seed {' / '.join(f'{v:.2f}' for v in values)}, mean {spread[0][col]:.2f}, "
                         f"largest distance from the mean {worst:.2f} ({within} ± 0.05)")
        text += ["", "## How much the seed matters (reslgan, walks and turns)", "", *lines]
    write_text(summary_md, "\n".join(text))


def _with_interval(value: float, half: float) -> str:
    if not np.isfinite(value):
        return "n/a"
    return f"{value:.3g}" if not np.isfinite(half) else f"{value:.3g} ± {half:.2g}"
