"""CMU trial index: trial ids, descriptions, true capture frame rates and coarse (action, style) labels.

Why: Hahne's BVH release writes ``Frame Time: .0083333`` (120 fps) into every file, but 326 trials were
captured at 60 fps (``framerate`` column of ``CMU_data.csv``); the pipeline must know the real rate or those
trials play twice too fast. Descriptions also give the action/style labels for CMU clips.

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
    "parse_index_text",
    "capture_fps",
    "label_for",
]

# Subjects whose every trial was captured at 60 fps (CMU_data.csv, framerate column).
SIXTY_FPS_SUBJECTS: frozenset[int] = frozenset({33, 34, 42, 60, 61, 62, 74, 75, 77, 79, 80, 87, 88, 89})
# Subjects with a mix of 60 and 120 fps trials: only the index CSV can tell which.
PARTLY_SIXTY_FPS_SUBJECTS: frozenset[int] = frozenset({136})
DEFAULT_FPS = 120.0

_TRIAL_RE = re.compile(r"^\s*(\d{1,3})_(\d{1,3})\s*$")
_INDEX_LINE_RE = re.compile(r"^(\d{2,3})_(\d{2,3})[\t ]+(.*?)\s*$")
_REQUIRED_COLUMNS = ("Subject", "Trial #", "Motion Description", "framerate")


class CmuIndexError(ValueError):
    """A malformed index file or an unknown trial; the message names the file (and line)."""


@dataclass(frozen=True)
class CmuTrial:
    """One CMU trial. ``fps`` is the capture rate, None when the index does not say (index text)."""

    subject: int
    trial: int
    description: str
    fps: float | None = None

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


def parse_index_text(path: str | Path) -> dict[str, CmuTrial]:
    """Read Hahne's ``cmu-mocap-index-text.txt`` (lines ``07_01<TAB>walk``); other lines are ignored.

    The text index has no frame rate, so ``fps`` is None (``capture_fps`` then uses the built-in table).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig", errors="replace")
    except OSError as exc:
        raise CmuIndexError(f"{path}: cannot read CMU index text: {exc}") from exc
    out: dict[str, CmuTrial] = {}
    for lineno, line in enumerate(text.splitlines(), start=1):
        m = _INDEX_LINE_RE.match(line)
        if not m:
            continue
        entry = CmuTrial(int(m.group(1)), int(m.group(2)), m.group(3))
        if entry.trial_id in out and out[entry.trial_id].description != entry.description:
            raise CmuIndexError(f"{path}:{lineno}: trial {entry.trial_id} listed twice with different text")
        out[entry.trial_id] = entry
    if not out:
        raise CmuIndexError(f"{path}: no trial lines ('07_01<TAB>description') found")
    return out


def capture_fps(trial: str, index: Mapping[str, CmuTrial] | None = None) -> float:
    """True capture rate of a CMU trial: from ``index`` when it has a rate, else the built-in table.

    Raises CmuIndexError for subject 136 without an index that has rates, since only part of it is 60 fps.
    """
    tid = _canonical(trial)
    subject, _ = parse_trial_id(tid)
    if index is not None:
        entry = index.get(tid)
        if entry is not None and entry.fps is not None:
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


# --- labels -------------------------------------------------------------------------------------------------

_WALK_RE = re.compile(r"\bwalk|\bmarch")
_RUN_RE = re.compile(r"\b(?:run|runs|running|jog|jogs|jogging)\b")
# (pattern on the lower-cased, CamelCase-split description, style). First match in this order wins.
_STYLE_RULES: tuple[tuple[re.Pattern[str], str], ...] = tuple(
    (re.compile(p), s)
    for p, s in (
        (r"\bzombie", "zombie"),
        (r"\bdrunk", "drunk"),
        (r"\bdepressed|\bmope", "depressed"),
        (r"\bold man\b|\bold\b|\belderly", "old"),
        (r"\bsexy", "sexy"),
        (r"\btired|\bexhausted|\bfatigue", "tired"),
        (r"\bsad\b", "sad"),
        (r"\bhappy|\bjoy\b|\belated|\bexcited|\bjaunt", "happy"),
        (r"\bang(?:er|ry|rily)\b", "angry"),
        (r"\bsneak|\bstealth|\bcreeping", "sneaky"),
        (r"\bstrut", "strutting"),
        (r"\bchildish", "childish"),
        (r"\bproud|\bconfident", "proud"),
        (r"\bscared", "scared"),
        (r"\bshy\b", "shy"),
        (r"\bclumsy", "clumsy"),
        (r"\bcool\b", "cool"),
        (r"\blavish", "lavish"),
        (r"\bmarch", "marching"),
        (r"\brelaxed", "relaxed"),
        (r"\brushed", "rushed"),
        (r"\bmacho|\bstrong man\b|\bmuscular", "macho"),
        (r"\bhurt|\bwounded|\bpainful|\blimp\b|\bhobble|\bbad leg|\bachey", "injured"),
        (r"\bmumm(?:y|ies)", "mummy"),
        (r"\bgangly", "gangly"),
        (r"\bgraceful", "graceful"),
        (r"\bstern", "stern"),
        (r"\bcat\b", "cat"),
        (r"\bchicken", "chicken"),
        (r"\bdinosaur", "dinosaur"),
    )
)
# Subject 142 ("Stylized Walks") describes each trial by its style only ("Childish", "Sexy").
_WALK_ONLY_SUBJECTS = frozenset({142})


def label_for(description: str, *, subject: int | None = None) -> tuple[str, str]:
    """Coarse ``(action, style)`` from a CMU description, by keyword.

    action: "walk" or "run" (run, running, jog, "run/jog") by whichever word comes first, else "other";
    for subject 142 (Stylized Walks, descriptions are style names only) a description without an action word
    is a walk. style: the first matching keyword (zombie, drunk, depressed, old man/elderly -> "old", sexy,
    sad, happy, angry, sneaky, ...), else "neutral" (meaning no style word, e.g. "walk", "Normal Walk").
    CamelCase descriptions ("ZombieWalk") are split into words first.
    """
    text = re.sub(r"(?<=[a-z])(?=[A-Z])", " ", description or "").lower()
    text = text.replace("elderlyman", "elderly man")
    walk = _WALK_RE.search(text)
    run = _RUN_RE.search(text)
    if walk and (not run or walk.start() < run.start()):
        action = "walk"
    elif run:
        action = "run"
    elif subject in _WALK_ONLY_SUBJECTS and not re.search(r"\bjump", text):
        action = "walk"
    else:
        action = "other"
    for pattern, style in _STYLE_RULES:
        if pattern.search(text):
            return action, style
    return action, "neutral"
