"""The clip store: retargeted clips (features, positions, contacts, labels) in HDF5 batch files.

The data stage writes one store file per batch of source files; windows, evaluation and stylization
read whole clips back from it. Each clip is an HDF5 group named by its clip id with datasets
``features`` (T, 66), ``positions`` (T, 21, 3), ``contacts`` (T, 4) (float32) and its labels as
attributes.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from reslgan.common.atomic import atomic_output

LABEL_FIELDS = ("source", "subject", "action", "style", "family")


@dataclass
class Clip:
    """One retargeted clip on the canonical skeleton at ``fps``."""

    name: str
    features: np.ndarray  # (T, 66)
    positions: np.ndarray  # (T, 21, 3) metres
    contacts: np.ndarray  # (T, 4)
    start: np.ndarray  # (3,) root x, z, heading of frame 0 (for decoding features back to world)
    fps: float
    labels: dict[str, str] = field(default_factory=dict)

    @property
    def n_frames(self) -> int:
        return int(self.features.shape[0])

    @property
    def style(self) -> str:
        return self.labels.get("style", "")

    @property
    def action(self) -> str:
        return self.labels.get("action", "")


def write_store(clips: Iterable[Clip], path: Path) -> int:
    """Write clips to ``path`` atomically (temp name, then rename); returns how many were written."""
    count = 0
    with atomic_output(path) as tmp, h5py.File(tmp, "w") as fh:
        for clip in clips:
            if clip.name in fh:
                raise ValueError(f"duplicate clip id {clip.name!r} in {path}")
            group = fh.create_group(clip.name)
            group.create_dataset("features", data=clip.features.astype(np.float32))
            group.create_dataset("positions", data=clip.positions.astype(np.float32))
            group.create_dataset("contacts", data=clip.contacts.astype(np.float32))
            group.attrs["start"] = np.asarray(clip.start, dtype=np.float64)
            group.attrs["fps"] = float(clip.fps)
            for key in LABEL_FIELDS:
                group.attrs[key] = str(clip.labels.get(key, ""))
            count += 1
    return count


def iter_clips(paths: Iterable[Path], names: set[str] | None = None) -> Iterator[Clip]:
    """Yield the clips of the given store files in file then name order (only ``names`` if given)."""
    for path in paths:
        with h5py.File(path, "r") as fh:
            for name in sorted(fh):
                if names is not None and name not in names:
                    continue
                group = fh[name]
                yield Clip(
                    name=name,
                    features=group["features"][()],
                    positions=group["positions"][()],
                    contacts=group["contacts"][()],
                    start=np.asarray(group.attrs["start"], dtype=np.float64),
                    fps=float(group.attrs["fps"]),
                    labels={key: str(group.attrs.get(key, "")) for key in LABEL_FIELDS},
                )


def load_clips(paths: Iterable[Path], names: set[str] | None = None) -> list[Clip]:
    """All clips (or those in ``names``) of the given store files, as a list."""
    return list(iter_clips(paths, names))
