"""Shared fixtures: the real mocap folder beside the repository (skipped with a reason when absent)."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_MOCAP = REPO.parent / "shared" / "mocap"


@pytest.fixture(scope="session")
def shared_mocap() -> Path:
    """Path to ../shared/mocap; skips the test when it is not there (a user's machine)."""
    if not (SHARED_MOCAP / "MANIFEST.tsv").is_file():
        pytest.skip(f"real mocap data not found at {SHARED_MOCAP} (only present in the dev/CI sandbox)")
    return SHARED_MOCAP


@pytest.fixture(scope="session")
def shared_manifest(shared_mocap: Path) -> list[dict[str, str]]:
    """Rows of ../shared/mocap/MANIFEST.tsv as dicts (relpath, skeleton, fps, style, action, ...)."""
    with open(shared_mocap / "MANIFEST.tsv", newline="") as fh:
        return list(csv.DictReader(fh, delimiter="\t"))


@pytest.fixture(scope="module")
def torch_one_thread():
    """Small models gain nothing from intra-op threads, and on a shared 2-core box they spin-wait."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="session")
def tiny_model(shared_mocap: Path, tmp_path_factory) -> Path:
    """A real (ci-sized) Res-LGAN model file: refine pretraining + GAN on windows of three real clips."""
    from reslgan import dataset
    from reslgan.clips import write_store
    from reslgan.shards import write_shards
    from reslgan.train.gan import train_gan
    from reslgan.train.refine import pretrain_refine

    root = tmp_path_factory.mktemp("tiny_model")
    rows = [
        {"clip": "neutral", "path": str(shared_mocap / "cmu/mb2010/12_01.bvh"), "action": "walk", "style": "neutral"},
        {"clip": "tired", "path": str(shared_mocap / "styled/bandai1/dataset-1_walk_tired_001.bvh"),
         "action": "walk", "style": "tired"},
        {"clip": "old", "path": str(shared_mocap / "styled/bandai1/dataset-1_walk_old_001.bvh"),
         "action": "walk", "style": "old"},
    ]  # fmt: skip
    write_store([dataset.prepare_clip(row, 60.0) for row in rows], root / "store.h5")
    write_shards([root / "store.h5"], root / "shards", window=60, stride=30, val_fraction=0.0, test_fraction=0.0)
    index, stats = root / "shards" / "index.parquet", root / "shards" / "stats.npz"
    cfg = {"preset": "ci"}
    pretrain_refine(index, stats, root / "refine.pt", root / "r.csv", root / "r.png", cfg, 0, "cpu")
    train_gan(index, stats, root / "refine.pt", root / "gan.npz", root / "g.csv", root / "g.png", cfg, "full", 0, "cpu")
    return root / "gan.npz"


def workflow_copy(tmp_path: Path) -> Path:
    """A scratch copy of the workflow (Snakefile, config, workflow/) to run snakemake in, outside the checkout."""
    work = tmp_path / "wf"
    work.mkdir()
    for name in ("Snakefile", "config.yaml"):
        shutil.copy(REPO / name, work / name)
    for name in ("workflow", "config"):
        shutil.copytree(REPO / name, work / name, ignore=shutil.ignore_patterns("__pycache__"))
    return work
