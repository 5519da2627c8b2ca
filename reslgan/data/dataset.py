"""The data stage: a catalogue of labelled BVH files → retargeted clips in clip-store batches, with rejects.

The catalogue (``catalog.tsv``) is the one table every source kind produces (CMU download, a local
``bvh_dir`` with a labels table, or the synthetic generator): one row per file with columns
``clip, path, action, style, subject, skeleton, fps``. ``fps`` is the capture rate when the file's
``Frame Time`` is wrong (CMU trials captured at 60 fps), else empty. ``prepare_batch`` turns every
n-th row into a :class:`reslgan.data.clips.Clip`; a file that fails goes to the rejects table with the
stage and the reason, and the batch goes on (``on_bad_input="skip"``) or stops (``"fail"``).
"""

from __future__ import annotations

import csv
import re
import sys
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from reslgan.mocap import bvh, retarget
from reslgan.data import features
from reslgan.common.atomic import write_tsv
from reslgan.data.clips import Clip, write_store
from reslgan.data.shards import ShardSummary, write_shards

CATALOG_FIELDS = ("clip", "path", "action", "style", "subject", "skeleton", "fps")
REJECT_FIELDS = ("file", "stage", "reason")


class DataError(ValueError):
    """A bad input file or table; the message names the file (and line where it applies)."""


@dataclass
class BatchSummary:
    clips: int
    rejected: int
    frames: int


def clip_id(relpath: str) -> str:
    """A stable clip id from a file's path relative to its source: folders joined by '__', no extension."""
    stem = re.sub(r"\.bvh$", "", relpath, flags=re.IGNORECASE)
    return re.sub(r"[^A-Za-z0-9_.-]+", "__", stem.replace("\\", "/").replace("/", "__"))


def read_table(path: Path) -> list[dict[str, str]]:
    """Rows of a TSV or CSV labels table (delimiter from the extension, else sniffed)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise DataError(f"{path}: cannot read labels table: {exc.strerror}") from None
    delimiter = "\t" if path.suffix.lower() in (".tsv", ".tab") else "," if path.suffix.lower() == ".csv" else None
    if delimiter is None:
        delimiter = "\t" if "\t" in text.splitlines()[0] else ","
    rows = list(csv.DictReader(text.splitlines(), delimiter=delimiter))
    if not rows:
        raise DataError(f"{path}: labels table has no rows")
    return rows


def catalog_from_table(
    labels_path: Path,
    root: Path | None = None,
    *,
    styles: list[str] | None = None,
    style_map: dict[str, str] | None = None,
    skeleton_aliases: dict[str, str] | None = None,
) -> tuple[list[dict], list[dict]]:
    """Catalogue rows for a ``bvh_dir`` source, and rows kept out by the ``styles`` filter (as rejects).

    The labels table needs a ``path`` (or ``relpath``) column relative to ``root`` (default: the
    table's folder) and ``action`` and ``style``; ``subject``, ``skeleton`` and ``fps`` are optional.
    ``skeleton`` is empty or ``auto`` (detect from joint names), a family name, a joint-map YAML path
    (relative to ``root``), or a name that ``skeleton_aliases`` maps to one of those.
    """
    labels_path = Path(labels_path)
    root = Path(root) if root is not None else labels_path.parent
    rows, kept_out = [], []
    for line, row in enumerate(read_table(labels_path), start=2):
        rel = row.get("path") or row.get("relpath")
        if not rel:
            raise DataError(f"{labels_path}:{line}: no 'path' (or 'relpath') value")
        for key in ("action", "style"):
            if not row.get(key):
                raise DataError(f"{labels_path}:{line}: no {key!r} value for {rel}")
        style = (style_map or {}).get(row["style"], row["style"])
        path = (root / rel).resolve()
        if styles is not None and style not in styles:
            kept_out.append({"file": str(path), "stage": "select", "reason": f"style {style!r} not in config styles"})
            continue
        skeleton = _skeleton_spec(row.get("skeleton", ""), skeleton_aliases or {}, root, f"{labels_path}:{line}")
        rows.append(
            {"clip": clip_id(rel), "path": str(path), "action": row["action"], "style": style,
             "subject": row.get("subject", ""), "skeleton": skeleton, "fps": row.get("fps", "")}
        )  # fmt: skip
    return rows, kept_out


def _skeleton_spec(value: str, aliases: dict[str, str], root: Path, where: str) -> str:
    value = aliases.get(value, value).strip()
    if value in ("", "auto") or value in retarget.FAMILIES:
        return value or "auto"
    if value.lower().endswith((".yaml", ".yml")):
        return str((root / value).resolve())
    raise DataError(
        f"{where}: unknown skeleton {value!r}: use 'auto', one of {', '.join(retarget.FAMILIES)}, "
        "a joint-map .yaml path, or map it with the source's skeleton_aliases"
    )


def prepare_clip(row: dict[str, str], fps: float) -> Clip:
    """Read, clean, retarget and encode one catalogue row (raises BVHError / RetargetError / DataError)."""
    fps_in = float(row["fps"]) if row.get("fps") else None
    result = retarget.load_canonical(row["path"], row.get("skeleton") or "auto", fps, fps_in)
    positions = result.positions
    return Clip(
        name=row["clip"],
        features=features.encode(positions, fps),
        positions=positions,
        contacts=features.foot_contacts(positions, fps),
        start=features.root_start(positions, fps),
        fps=fps,
        labels={"source": row["path"], "subject": row.get("subject", ""), "action": row["action"],
                "style": row["style"], "family": result.family},
    )  # fmt: skip


def prepare_batch(
    catalog_path: Path,
    batch: int,
    n_batches: int,
    store_path: Path,
    rejects_path: Path,
    *,
    fps: float = 60.0,
    on_bad_input: str = "skip",
    progress: bool = True,
) -> BatchSummary:
    """Prepare every ``n_batches``-th catalogue row starting at ``batch`` into one clip-store file."""
    if on_bad_input not in ("skip", "fail"):
        raise ValueError(f"on_bad_input must be 'skip' or 'fail', got {on_bad_input!r}")
    rows = read_table(catalog_path)[batch::n_batches]
    clips: list[Clip] = []
    rejects: list[dict] = []
    for row in tqdm(rows, desc=f"prepare {batch + 1}/{n_batches}", unit="file", disable=not progress):
        try:
            clips.append(prepare_clip(row, fps))
        except (bvh.BVHError, retarget.RetargetError, DataError, OSError) as exc:
            stage = "parse" if isinstance(exc, bvh.BVHError | OSError) else "retarget"
            if on_bad_input == "fail":
                raise DataError(f"{stage} failed (on_bad_input: fail): {exc}") from exc
            rejects.append({"file": row["path"], "stage": stage, "reason": _one_line(exc)})
    write_store(clips, store_path)
    write_tsv(rejects_path, rejects, REJECT_FIELDS)
    return BatchSummary(len(clips), len(rejects), int(sum(c.n_frames for c in clips)))


def merge_rejects(tables: Iterable[Path], out_path: Path) -> int:
    """Concatenate rejects tables (file, stage, reason) into one; returns the row count."""
    rows: list[dict] = []
    for path in tables:
        if Path(path).is_file() and Path(path).stat().st_size:
            rows.extend(csv.DictReader(open(path, newline=""), delimiter="\t"))
    write_tsv(out_path, rows, REJECT_FIELDS)
    return len(rows)


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def build_shards(
    store_paths: list[Path],
    rejects_tables: list[Path],
    shard_dir: Path,
    rejects_path: Path,
    *,
    windows: dict,
    split: dict,
    seed: int,
) -> ShardSummary:
    """Write the shards of all clip stores and one rejects table (bad files + clips too short to window)."""
    summary = write_shards(
        store_paths, shard_dir, window=int(windows["length"]), stride=int(windows["stride"]),
        val_fraction=float(split["val"]), test_fraction=float(split["test"]), seed=int(seed),
        windows_per_shard=int(windows.get("per_shard", 4096)),
    )  # fmt: skip
    merge_rejects([*rejects_tables, Path(shard_dir) / "excluded.tsv"], rejects_path)
    print(
        f"shards: {summary.n_windows} windows of {summary.n_clips} clips in {summary.n_shards} shard(s) "
        f"{summary.windows_per_split}; {summary.n_excluded} clip(s) shorter than one window",
        file=sys.stderr,
    )
    return summary
