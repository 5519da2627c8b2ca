"""The data stage glue: catalogue, batches with rejects, shards (windows, split by clip, stats)."""

from __future__ import annotations

import csv
from pathlib import Path

import h5py
import numpy as np
import pytest

from reslgan.common.atomic import write_tsv
from reslgan.data import dataset
from reslgan.data.clips import Clip, load_clips, write_store
from reslgan.data.shards import load_index, load_stats, load_windows, split_clips, write_shards
from reslgan.data.windows import window_starts
from reslgan.mocap import bvh

TWELVE_01 = "cmu/mb2010/12_01.bvh"


def _labels(path: Path, rows: list[dict]) -> Path:
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]), delimiter="\t")
        writer.writeheader()
        writer.writerows(rows)
    return path


def _tsv(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh, delimiter="\t"))


def test_window_starts_cover_the_end() -> None:
    assert window_starts(100, 120, 60).tolist() == []
    assert window_starts(120, 120, 60).tolist() == [0]
    assert window_starts(250, 120, 60).tolist() == [0, 60, 120, 130]


def test_split_is_by_clip_stratified_and_deterministic() -> None:
    styles = {f"c{i:02d}": ("neutral" if i % 3 else "tired") for i in range(30)}
    a = split_clips(styles, 0.1, 0.2, seed=3)
    assert a == split_clips(styles, 0.1, 0.2, seed=3)
    assert a != split_clips(styles, 0.1, 0.2, seed=4)
    for style in ("neutral", "tired"):
        names = [n for n, s in styles.items() if s == style]
        assert {a[n] for n in names} == {"train", "val", "test"}
    assert split_clips({"only": "zombie"}, 0.1, 0.2, 0) == {"only": "train"}


def _clip(name: str, frames: int, style: str, rng: np.random.Generator) -> Clip:
    return Clip(name, rng.normal(size=(frames, 66)), np.zeros((frames, 21, 3)), np.zeros((frames, 4)),
                np.zeros(3), 60.0, {"style": style, "action": "walk", "source": f"/x/{name}.bvh"})  # fmt: skip


def test_shards_windows_index_stats(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    clips = [_clip(f"c{i}", 200 + 7 * i, "neutral" if i < 6 else "tired", rng) for i in range(12)]
    clips.append(_clip("short", 50, "neutral", rng))
    write_store(clips[:7], tmp_path / "b0.h5")
    write_store(clips[7:], tmp_path / "b1.h5")
    summary = write_shards([tmp_path / "b0.h5", tmp_path / "b1.h5"], tmp_path / "sh", window=60, stride=30,
                           seed=1, windows_per_shard=25)  # fmt: skip
    assert summary.n_clips == 12 and summary.n_excluded == 1
    index = load_index(tmp_path / "sh" / "index.parquet")
    assert len(index["row"]) == summary.n_windows == sum(len(window_starts(c.n_frames, 60, 30)) for c in clips)
    # no clip in two splits
    for name in set(index["clip"]):
        assert len(set(index["split"][index["clip"] == name])) == 1
    # every window equals the clip's frames at its start
    windows, cols = load_windows(tmp_path / "sh" / "index.parquet")
    by_name = {c.name: c for c in clips}
    for k in range(0, len(windows), 7):
        clip = by_name[cols["clip"][k]]
        start = int(cols["start"][k])
        np.testing.assert_array_equal(windows[k], clip.features[start : start + 60].astype(np.float32))
    with h5py.File(tmp_path / "sh" / "shard_000.h5") as fh:
        assert fh["windows"].dtype == np.float32 and fh["windows"].chunks == (1, 60, 66)
    # statistics come from the train split only
    train, _ = load_windows(tmp_path / "sh" / "index.parquet", "train")
    mean, std = load_stats(tmp_path / "sh" / "stats.npz")
    np.testing.assert_allclose(mean, train.reshape(-1, 66).mean(0), atol=1e-5)
    np.testing.assert_allclose(std, train.reshape(-1, 66).std(0), atol=1e-5)
    excluded = _tsv(tmp_path / "sh" / "excluded.tsv")
    assert excluded == [{"file": "/x/short.bvh", "stage": "shards",
                         "reason": "clip short has 50 frames, shorter than one window (60)"}]  # fmt: skip


def test_prepare_batch_rejects_bad_files_and_keeps_good(tmp_path: Path, shared_mocap: Path) -> None:
    (tmp_path / "bad.bvh").write_text("HIERARCHY\nROOT Hips\n{\n")
    (tmp_path / "weird.bvh").write_text(
        "HIERARCHY\nROOT Thing\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n"
        " End Site\n {\n OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.1\n0 0 0\n0 0 1\n"
    )
    rows = [
        {"path": str(shared_mocap / TWELVE_01), "action": "walk", "style": "neutral", "subject": "cmu12"},
        {"path": "bad.bvh", "action": "walk", "style": "neutral", "subject": "x"},
        {"path": "weird.bvh", "action": "walk", "style": "neutral", "subject": "x"},
        {"path": "missing.bvh", "action": "walk", "style": "neutral", "subject": "x"},
    ]
    labels = _labels(tmp_path / "labels.tsv", rows)
    catalog, kept_out = dataset.catalog_from_table(labels)
    assert kept_out == []
    write_tsv(tmp_path / "catalog.tsv", catalog, dataset.CATALOG_FIELDS)
    summary = dataset.prepare_batch(tmp_path / "catalog.tsv", 0, 1, tmp_path / "store.h5", tmp_path / "rej.tsv",
                                    progress=False)  # fmt: skip
    assert (summary.clips, summary.rejected) == (1, 3)
    rejects = {Path(r["file"]).name: r for r in _tsv(tmp_path / "rej.tsv")}
    assert rejects["bad.bvh"]["stage"] == "parse" and "bad.bvh:" in rejects["bad.bvh"]["reason"]
    assert rejects["weird.bvh"]["stage"] == "retarget" and "joint-map" in rejects["weird.bvh"]["reason"]
    assert rejects["missing.bvh"]["stage"] == "parse"
    (clip,) = load_clips([tmp_path / "store.h5"])
    assert clip.features.shape == (262, 66) and clip.positions.shape == (262, 21, 3)  # T-pose dropped, 60 fps
    assert clip.labels["family"] == "cmu_mb2010_31j" and clip.fps == 60.0

    with pytest.raises(dataset.DataError, match=r"on_bad_input: fail.*bad\.bvh:\d+"):
        dataset.prepare_batch(tmp_path / "catalog.tsv", 0, 1, tmp_path / "s2.h5", tmp_path / "r2.tsv",
                              on_bad_input="fail", progress=False)  # fmt: skip
    assert not (tmp_path / "s2.h5").exists() and not (tmp_path / "r2.tsv").exists()


def test_catalog_errors_name_file_and_line(tmp_path: Path) -> None:
    labels = _labels(tmp_path / "l.tsv", [{"path": "a.bvh", "action": "walk", "style": "neutral"},
                                          {"path": "b.bvh", "action": "", "style": "neutral"}])  # fmt: skip
    with pytest.raises(dataset.DataError, match=r"l\.tsv:3: no 'action' value for b\.bvh"):
        dataset.catalog_from_table(labels)
    labels = _labels(tmp_path / "m.tsv", [{"path": "a.bvh", "action": "walk", "style": "neutral",
                                           "skeleton": "robot"}])  # fmt: skip
    with pytest.raises(dataset.DataError, match=r"m\.tsv:2: unknown skeleton 'robot'"):
        dataset.catalog_from_table(labels)
    rows, kept_out = dataset.catalog_from_table(labels, skeleton_aliases={"robot": "auto"}, styles=["tired", "x"])
    assert rows == [] and kept_out[0]["stage"] == "select"


def test_clip_ids_are_stable() -> None:
    name = dataset.clip_id("styled/bandai1/dataset-1_walk_normal_001.bvh")
    assert name == "styled__bandai1__dataset-1_walk_normal_001"
    assert dataset.clip_id("a b/c.BVH") == "a__b__c"


def test_real_file_round_trip_through_store(tmp_path: Path, shared_mocap: Path) -> None:
    row = {"clip": "x", "path": str(shared_mocap / TWELVE_01), "action": "walk", "style": "neutral",
           "subject": "s", "skeleton": "auto", "fps": ""}  # fmt: skip
    clip = dataset.prepare_clip(row, 60.0)
    write_store([clip], tmp_path / "s.h5")
    (back,) = load_clips([tmp_path / "s.h5"])
    np.testing.assert_allclose(back.positions, clip.positions, atol=1e-6)
    assert bvh.read(row["path"]).n_frames == 524
