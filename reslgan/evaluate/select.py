"""Which clips an evaluation uses: the neutral inputs of one split, and real clips of every style.

Clips are whole clips from the clip store (not windows), chosen by name from the shard index, so every
method gets exactly the same inputs and the split a clip belongs to is the one the data stage gave it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from reslgan.data.clips import Clip, load_clips
from reslgan.data.shards import SPLITS


@dataclass
class Inputs:
    """The input clips, the split they come from and what the selection had to say about them."""

    clips: list[Clip]
    split: str
    notes: list[str] = field(default_factory=list)


def clip_names(index: Mapping[str, np.ndarray], split: str, style: str) -> list[str]:
    """Sorted clip names of ``style`` in ``split``."""
    return sorted(set(index["clip"][(index["split"] == split) & (index["style"] == style)].tolist()))


def select_inputs(
    index: Mapping[str, np.ndarray], stores: Sequence[Path], neutral: str, max_clips: int | None, split: str = "test"
) -> Inputs:
    """Whole ``neutral`` clips of ``split`` (the test split's fall back to the val split's when it has none)."""
    if split not in SPLITS:
        raise ValueError(f"evaluate.split must be one of {', '.join(SPLITS)}, got {split!r}")
    notes = []
    names = clip_names(index, split, neutral)
    if not names and split == "test":
        names, split = clip_names(index, "val", neutral), "val"
        notes.append(f"the test split has no {neutral!r} clips: the val split's are the inputs")
    if not names:
        raise ValueError(f"no {neutral!r} clips in the {split} split of the index; nothing to stylise")
    if max_clips is not None and len(names) > int(max_clips):
        notes.append(f"inputs capped at {int(max_clips)} of {len(names)} {split} {neutral!r} clips (max_clips)")
        names = names[: int(max_clips)]
    clips = sorted(load_clips(stores, set(names)), key=lambda c: c.name)
    missing = sorted(set(names) - {c.name for c in clips})
    if missing:
        raise ValueError(
            f"clip(s) {missing[:5]} of the index are in none of the clip stores {[str(p) for p in stores]}"
        )
    return Inputs(clips, split, notes)


def real_clips(
    index: Mapping[str, np.ndarray], stores: Sequence[Path], styles: Sequence[str], split: str = "test"
) -> dict[str, tuple[str, list[Clip]]]:
    """Per style its real clips of ``split`` (else the other splits, test before val before train), with the split."""
    order = [split, *(s for s in ("test", "val", "train") if s != split)]
    wanted: dict[str, tuple[str, list[str]]] = {}
    for style in styles:
        for name in order:
            names = clip_names(index, name, style)
            if names:
                wanted[style] = (name, names)
                break
    names = {n for _, ns in wanted.values() for n in ns}
    by_name = {c.name: c for c in load_clips(stores, names)} if names else {}
    return {s: (split_, [by_name[n] for n in ns if n in by_name]) for s, (split_, ns) in wanted.items()}


def data_counts(index: Mapping[str, np.ndarray]) -> list[dict]:
    """Clips and windows per split and style (and in all), from the shard index."""
    rows = []
    for style in [*sorted(set(index["style"].tolist())), None]:
        row: dict[str, object] = {"style": style or "all"}
        for split in SPLITS:
            m = (index["split"] == split) & (True if style is None else index["style"] == style)
            row[f"{split}_clips"] = len(set(index["clip"][m].tolist()))
            row[f"{split}_windows"] = int(np.sum(m))
        rows.append(row)
    return rows
