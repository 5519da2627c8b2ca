"""Windows of clips in HDF5 shards, a Parquet index, a split by clip and normalisation statistics.

Layout of a shard directory:
  shard_000.h5 ...  datasets ``windows`` float32 (N, W, 66) and ``contacts`` float32 (N, W, 4), chunked
                    one window per chunk, uncompressed (see bench/shards.py);
  index.parquet     one row per window: shard, row, clip, source, subject, action, style, family, start, split;
  stats.npz         ``mean`` and ``std`` (66,) float32 over the train split's frames (std floored at 1e-3);
  excluded.tsv      clips kept out of the shards (too short for one window), with the reason.

The split is by clip (no clip has windows in two splits), stratified by style, and a pure function of
the clip names and the seed.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from reslgan.common.atomic import atomic_output, write_tsv
from reslgan.data.clips import LABEL_FIELDS, iter_clips
from reslgan.data.windows import window_starts

STD_FLOOR = 1e-3
SPLITS = ("train", "val", "test")


@dataclass
class ShardSummary:
    n_windows: int
    n_clips: int
    n_excluded: int
    n_shards: int
    windows_per_split: dict[str, int]


def split_clips(
    clip_styles: dict[str, str], val_fraction: float, test_fraction: float, seed: int
) -> dict[str, str]:
    """Assign each clip to train/val/test, per style, deterministically for ``seed``.

    A style with at least 3 clips gets at least one val and one test clip; with 2 clips, one test clip.
    """
    rng = np.random.default_rng(seed)
    split: dict[str, str] = {}
    by_style: dict[str, list[str]] = {}
    for name, style in clip_styles.items():
        by_style.setdefault(style, []).append(name)
    for style in sorted(by_style):
        names = sorted(by_style[style])
        order = [names[i] for i in rng.permutation(len(names))]
        n = len(order)
        n_test = max(1, round(n * test_fraction)) if n >= 2 else 0
        n_val = max(1, round(n * val_fraction)) if n >= 3 else 0
        for i, name in enumerate(order):
            split[name] = "test" if i < n_test else "val" if i < n_test + n_val else "train"
    return split


def write_shards(
    store_paths: Iterable[Path],
    out_dir: Path,
    *,
    window: int,
    stride: int,
    val_fraction: float = 0.1,
    test_fraction: float = 0.15,
    seed: int = 0,
    windows_per_shard: int = 4096,
) -> ShardSummary:
    """Cut every clip of the stores into windows and write shards, index, stats and exclusions."""
    store_paths = [Path(p) for p in store_paths]
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    windows: list[np.ndarray] = []
    contacts: list[np.ndarray] = []
    rows: list[dict] = []
    excluded: list[dict] = []
    clip_styles: dict[str, str] = {}
    for clip in iter_clips(store_paths):
        starts = window_starts(clip.n_frames, window, stride)
        if len(starts) == 0:
            excluded.append(
                {"file": clip.labels.get("source") or clip.name, "stage": "shards",
                 "reason": f"clip {clip.name} has {clip.n_frames} frames, shorter than one window ({window})"}
            )  # fmt: skip
            continue
        clip_styles[clip.name] = clip.style
        idx = starts[:, None] + np.arange(window)[None, :]
        windows.append(clip.features[idx].astype(np.float32))
        contacts.append(clip.contacts[idx].astype(np.float32))
        for start in starts:
            rows.append({"clip": clip.name, **{k: clip.labels.get(k, "") for k in LABEL_FIELDS}, "start": int(start)})
    if not rows:
        raise ValueError(f"no clip in {len(store_paths)} store file(s) is at least one window ({window} frames) long")
    split = split_clips(clip_styles, val_fraction, test_fraction, seed)
    all_windows = np.concatenate(windows)
    all_contacts = np.concatenate(contacts)
    for row in rows:
        row["split"] = split[row["clip"]]

    n_shards = int(np.ceil(len(rows) / windows_per_shard))
    for k in range(n_shards):
        lo, hi = k * windows_per_shard, min(len(rows), (k + 1) * windows_per_shard)
        name = f"shard_{k:03d}.h5"
        _write_shard(out_dir / name, all_windows[lo:hi], all_contacts[lo:hi])
        for r in range(lo, hi):
            rows[r]["shard"] = name
            rows[r]["row"] = r - lo

    train = np.array([row["split"] == "train" for row in rows])
    frames = all_windows[train].reshape(-1, all_windows.shape[-1]) if train.any() else all_windows.reshape(-1, 66)
    mean = frames.mean(axis=0, dtype=np.float64).astype(np.float32)
    std = np.maximum(frames.std(axis=0, dtype=np.float64), STD_FLOOR).astype(np.float32)
    _atomic_npz(out_dir / "stats.npz", mean=mean, std=std)
    columns = ["shard", "row", "clip", *LABEL_FIELDS, "start", "split"]
    table = pa.table({c: [row[c] for row in rows] for c in columns})
    _atomic(out_dir / "index.parquet", lambda p: pq.write_table(table, p))
    write_tsv(out_dir / "excluded.tsv", excluded, ("file", "stage", "reason"))
    counts = {s: int(sum(row["split"] == s for row in rows)) for s in SPLITS}
    return ShardSummary(len(rows), len(clip_styles), len(excluded), n_shards, counts)


def load_index(index_path: Path) -> dict[str, np.ndarray]:
    """The Parquet index as a dict of numpy columns."""
    table = pq.read_table(index_path)
    return {name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names}


def load_windows(
    index_path: Path, split: str | None = None, dataset: str = "windows"
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Windows (N, W, 66) float32 of one split (all when None), with their index columns, in index order.

    ``dataset="contacts"`` reads the windows' foot contacts (N, W, 4) instead, in the same order.
    """
    index_path = Path(index_path)
    columns = load_index(index_path)
    keep = np.ones(len(columns["row"]), bool) if split is None else columns["split"] == split
    columns = {k: v[keep] for k, v in columns.items()}
    n = len(columns["row"])
    if n == 0:
        return np.zeros((0, 0, 66 if dataset == "windows" else 4), np.float32), columns
    out: np.ndarray | None = None
    for shard in np.unique(columns["shard"]):
        where = np.flatnonzero(columns["shard"] == shard)
        with h5py.File(index_path.parent / shard, "r") as fh:
            data = fh[dataset][()][columns["row"][where]]
        if out is None:
            out = np.empty((n, *data.shape[1:]), np.float32)
        out[where] = data
    assert out is not None
    return out, columns


def load_stats(stats_path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Normalisation ``(mean, std)``, each (66,) float32."""
    with np.load(stats_path) as data:
        return data["mean"].astype(np.float32), data["std"].astype(np.float32)


def _write_shard(path: Path, windows: np.ndarray, contacts: np.ndarray) -> None:
    def write(tmp: Path) -> None:
        with h5py.File(tmp, "w") as fh:
            fh.create_dataset("windows", data=windows, chunks=(1, *windows.shape[1:]))
            fh.create_dataset("contacts", data=contacts, chunks=(1, *contacts.shape[1:]))

    _atomic(path, write)


def _atomic_npz(path: Path, **arrays: np.ndarray) -> None:
    def write(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)

    _atomic(path, write)


def _atomic(path: Path, write) -> None:
    """Call ``write(tmp)`` and rename tmp to ``path``; nothing is left at either name on failure."""
    with atomic_output(path) as tmp:
        write(tmp)
