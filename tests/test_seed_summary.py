"""The seed summary's per-style table and seed spread, from hand-made evaluation folders."""

from __future__ import annotations

import math
from pathlib import Path

from reslgan.evaluate.aggregate import (
    HEADLINE_COLUMNS,
    PER_STYLE_COLUMNS,
    seed_style_rows,
    seed_table,
)
from reslgan.evaluate.report import csv_text
from reslgan.evaluate.seeds import write_seed_summary


def _eval_dir(root: Path, sra: float, old_pose: float) -> Path:
    root.mkdir()
    head = {c: 0.5 for c in HEADLINE_COLUMNS}
    head.update(method="reslgan", group="walk+turn", n=54, SRA=sra, SRA_pose=0.9)
    (root / "headline.csv").write_text(csv_text([head], HEADLINE_COLUMNS))
    rows = [{"group": "walk+turn", "style": "old", "method": "reslgan", "n": 9, "SRA": sra, "SRA_pose": old_pose,
             "FMD": 100.0, "FMD_vs_identity": 0.2},
            {"group": "walk+turn", "style": "old", "method": "offset", "n": 9, "SRA": 0.3, "SRA_pose": 0.6,
             "FMD": 200.0, "FMD_vs_identity": 0.4}]  # fmt: skip
    (root / "per_style.csv").write_text(csv_text(rows, PER_STYLE_COLUMNS))
    return root


def test_per_style_verdict_over_seeds_and_the_seed_spread(tmp_path: Path) -> None:
    dirs = [_eval_dir(tmp_path / "s0", 0.90, 0.50), _eval_dir(tmp_path / "s1", 0.80, 0.80)]
    write_seed_summary(dirs, [0, 1], tmp_path / "summary.md", tmp_path / "seeds.csv")
    text = (tmp_path / "summary.md").read_text()
    old = next(line for line in text.splitlines() if line.startswith("| old | reslgan |"))
    # means: SRA 0.85 (>= 0.80), pose-only 0.65 (< 0.70, but above the offset baseline's 0.60)
    assert "0.85" in old and "0.65" in old and "0.90 / 0.80" in old and "0.50 / 0.80" in old
    assert "not met: SRA_pose < 0.70" in old and "below offset" not in old
    assert "SRA: per seed 0.90 / 0.80, mean 0.85, largest distance from the mean 0.05 (within ± 0.05)" in text


def test_a_style_below_the_offset_baseline_is_named() -> None:
    rows = {0: [{"group": "walk+turn", "style": "tired", "method": "reslgan", "SRA": 0.9, "SRA_pose": 0.75,
                 "FMD_vs_identity": 0.1},
                {"group": "walk+turn", "style": "tired", "method": "offset", "SRA": 0.8, "SRA_pose": 0.81,
                 "FMD_vs_identity": 0.1}]}  # fmt: skip
    verdict = next(r for r in seed_style_rows(rows) if r["method"] == "reslgan")["verdict"]
    assert verdict == "not met: pose-only below offset (0.81)"


def test_a_seed_evaluated_before_a_column_existed_reads_as_missing() -> None:
    """A headline.csv written before contacts_kept existed beside a new one: the mean is the new seed's alone."""
    old = {c: 0.5 for c in HEADLINE_COLUMNS if c != "contacts_kept"}
    new = {c: 0.5 for c in HEADLINE_COLUMNS}
    for row, kept in ((old, None), (new, 0.96)):
        row.update(method="reslgan", group="walk+turn")
        if kept is not None:
            row["contacts_kept"] = kept
    (table,) = seed_table({0: [old], 1: [new]})
    assert table["contacts_kept"] == 0.96 and math.isnan(table["contacts_kept_ci95"])
    assert table["SRA"] == 0.5 and table["SRA_ci95"] == 0.0
