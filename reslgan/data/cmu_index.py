"""CMU trial index: trial ids, descriptions and true capture frame rates.

Why: Hahne's BVH release writes ``Frame Time: .0083333`` (120 fps) into every file, but 326 trials were
captured at 60 fps (``framerate`` column of ``CMU_data.csv``); the pipeline must know the real rate or those
trials play twice too fast. (Labels of CMU clips come from the config's ``download.trials``.)

Trial ids are printed as in the CMU index: 2-digit subject below 100 (``07_01``), 3-digit above (``137_16``),
trial number always 2 digits.
"""

from __future__ import annotations

import csv
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "CmuIndexError",
    "CmuTrial",
    "SIXTY_FPS_SUBJECTS",
    "PARTLY_SIXTY_FPS_SUBJECTS",
    "format_trial_id",
    "parse_trial_id",
    "load_cmu_index",
    "capture_fps",
]

# Subjects whose every trial was captured at 60 fps (CMU_data.csv, framerate column).
SIXTY_FPS_SUBJECTS: frozenset[int] = frozenset({33, 34, 42, 60, 61, 62, 74, 75, 77, 79, 80, 87, 88, 89})
# Subjects with a mix of 60 and 120 fps trials: only the index CSV can tell which.
PARTLY_SIXTY_FPS_SUBJECTS: frozenset[int] = frozenset({136})
DEFAULT_FPS = 120.0

_TRIAL_RE = re.compile(r"^\s*(\d{1,3})_(\d{1,3})\s*$")
_REQUIRED_COLUMNS = ("Subject", "Trial #", "Motion Description", "framerate")


class CmuIndexError(ValueError):
    """A malformed index file or an unknown trial; the message names the file (and line)."""


@dataclass(frozen=True)
class CmuTrial:
    """One row of ``CMU_data.csv``; ``fps`` is the trial's capture rate."""

    subject: int
    trial: int
    description: str
    fps: float

    @property
    def trial_id(self) -> str:
        return format_trial_id(self.subject, self.trial)


def format_trial_id(subject: int, trial: int) -> str:
    """``(7, 1) -> "07_01"``, ``(137, 16) -> "137_16"`` (the CMU index's own spelling)."""
    if subject < 1 or trial < 1:
        raise CmuIndexError(f"invalid CMU trial subject={subject} trial={trial}: both must be >= 1")
    return f"{subject:02d}_{trial:02d}"


def parse_trial_id(trial_id: str) -> tuple[int, int]:
    """``"07_01" -> (7, 1)``; also accepts unpadded ``"7_1"`` and padded ``"007_01"``."""
    m = _TRIAL_RE.match(str(trial_id))
    if not m or int(m.group(1)) < 1 or int(m.group(2)) < 1:
        raise CmuIndexError(
            f"invalid CMU trial id {trial_id!r}: expected SUBJECT_TRIAL like '07_01' or '137_16'"
        )
    return int(m.group(1)), int(m.group(2))


def _canonical(trial_id: str) -> str:
    return format_trial_id(*parse_trial_id(trial_id))


def load_cmu_index(csv_path: str | Path) -> dict[str, CmuTrial]:
    """Read ``CMU_data.csv`` (columns Subject, Trial #, Motion Description, framerate, ...) keyed by trial id."""
    path = Path(csv_path)
    try:
        fh = open(path, newline="", encoding="utf-8-sig")
    except OSError as exc:
        raise CmuIndexError(f"{path}: cannot read CMU index CSV: {exc}") from exc
    out: dict[str, CmuTrial] = {}
    with fh:
        reader = csv.DictReader(fh)
        missing = [c for c in _REQUIRED_COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise CmuIndexError(
                f"{path}:1: CMU index CSV lacks column(s) {missing}; found {reader.fieldnames}"
            )
        for row in reader:
            line = reader.line_num
            try:
                subject = int(row["Subject"])
                trial = int(row["Trial #"])
                fps = float(row["framerate"])
            except (TypeError, ValueError) as exc:
                raise CmuIndexError(
                    f"{path}:{line}: bad Subject/Trial #/framerate "
                    f"({row.get('Subject')!r}, {row.get('Trial #')!r}, {row.get('framerate')!r})"
                ) from exc
            if fps <= 0:
                raise CmuIndexError(f"{path}:{line}: framerate must be > 0, got {fps}")
            entry = CmuTrial(subject, trial, (row["Motion Description"] or "").strip(), fps)
            if entry.trial_id in out:
                raise CmuIndexError(f"{path}:{line}: duplicate trial {entry.trial_id}")
            out[entry.trial_id] = entry
    if not out:
        raise CmuIndexError(f"{path}: CMU index CSV has no rows")
    return out


def capture_fps(trial: str, index: Mapping[str, CmuTrial] | None = None) -> float:
    """True capture rate of a CMU trial: from ``index`` when it lists the trial, else the built-in table.

    Raises CmuIndexError for a subject-136 trial no index lists, since only part of 136 was captured at 60 fps.
    """
    tid = _canonical(trial)
    subject, _ = parse_trial_id(tid)
    if index is not None:
        entry = index.get(tid)
        if entry is not None:
            return float(entry.fps)
    if subject in SIXTY_FPS_SUBJECTS:
        return 60.0
    if subject in PARTLY_SIXTY_FPS_SUBJECTS:
        raise CmuIndexError(
            f"capture rate of CMU trial {tid} is unknown without the index: subject {subject} was captured "
            "partly at 60 fps and partly at 120 fps. Provide the CMU index CSV (CMU_data.csv, with its "
            "'framerate' column) via the config key download.index_csv."
        )
    return DEFAULT_FPS
