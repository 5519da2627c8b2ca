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


def _small_model(rows: list[dict], root: Path, window: int) -> Path:
    """A ci-sized model trained on the catalogue ``rows`` (real clips): refine pretraining + GAN, files in ``root``."""
    from reslgan.data import dataset
    from reslgan.data.clips import write_store
    from reslgan.data.shards import write_shards
    from reslgan.train.gan import train_gan
    from reslgan.train.refine import pretrain_refine

    write_store([dataset.prepare_clip(row, 60.0) for row in rows], root / "store.h5")
    write_shards([root / "store.h5"], root / "shards", window=window, stride=window // 2, val_fraction=0.0,
                 test_fraction=0.0)  # fmt: skip
    index, stats = root / "shards" / "index.parquet", root / "shards" / "stats.npz"
    cfg = {"preset": "ci"}
    pretrain_refine(index, stats, root / "refine.pt", root / "r.csv", root / "r.png", cfg, 0, "cpu")
    train_gan(index, stats, root / "refine.pt", root / "gan.npz", root / "g.csv", root / "g.png", cfg, "full", 0, "cpu")
    return root / "gan.npz"


@pytest.fixture(scope="session")
def tiny_model(shared_mocap: Path, tmp_path_factory) -> Path:
    """A real (ci-sized) Res-LGAN model file: refine pretraining + GAN on windows of three real clips."""
    rows = [
        {"clip": "neutral", "path": str(shared_mocap / "cmu/mb2010/12_01.bvh"), "action": "walk", "style": "neutral"},
        {"clip": "tired", "path": str(shared_mocap / "styled/bandai1/dataset-1_walk_tired_001.bvh"),
         "action": "walk", "style": "tired"},
        {"clip": "old", "path": str(shared_mocap / "styled/bandai1/dataset-1_walk_old_001.bvh"),
         "action": "walk", "style": "old"},
    ]  # fmt: skip
    return _small_model(rows, tmp_path_factory.mktemp("tiny_model"), window=60)


def workflow_copy(tmp_path: Path) -> Path:
    """A scratch copy of the workflow (Snakefile, config, workflow/) to run snakemake in, outside the checkout."""
    work = tmp_path / "wf"
    work.mkdir()
    for name in ("Snakefile", "config.yaml"):
        shutil.copy(REPO / name, work / name)
    for name in ("workflow", "config"):
        shutil.copytree(REPO / name, work / name, ignore=shutil.ignore_patterns("__pycache__"))
    return work


# ------------------------------------------------------------------------------ a tiny evaluation (shared)

EVAL_FPS = 30.0


def _tiny_data(root: Path) -> tuple[Path, list[Path]]:
    """Procedural CMU-skeleton walks and runs in three styles, retargeted like the data stage, in shards."""
    from reslgan.data import features, synthetic
    from reslgan.data.clips import Clip, write_store
    from reslgan.data.shards import write_shards
    from reslgan.mocap import retarget

    clips = []
    for style in ("neutral", "tired", "zombie"):
        for action in ("walk", "run"):
            for k in range(3):
                seed = 100 * k + len(clips)
                motion = synthetic.generate_clip(style, action, seed, 4.0, subject=f"s{k % 2}")
                p = retarget.retarget(retarget.drop_tpose_frame(motion), fps=EVAL_FPS).positions
                labels = {"source": f"{style}_{action}_{k}.bvh", "subject": f"s{k % 2}", "action": action,
                          "style": style, "family": "cmu_mb2010_31j"}  # fmt: skip
                clips.append(Clip(f"{style}_{action}_{k}", features.encode(p, EVAL_FPS), p,
                                  features.foot_contacts(p, EVAL_FPS), features.root_start(p, EVAL_FPS), EVAL_FPS,
                                  labels))  # fmt: skip
    store = root / "store.h5"
    write_store(clips, store)
    write_shards([store], root / "shards", window=40, stride=20, val_fraction=0.2, test_fraction=0.3, seed=0)
    return root / "shards", [store]


@pytest.fixture(scope="session")
def evaluated(tmp_path_factory) -> Path:
    """One whole evaluation (ci-sized refine net and three GANs on synthetic clips), shared by the report tests."""
    import torch

    pytest.importorskip("reslgan.evaluate.baselines")
    from reslgan.evaluate.run import evaluate
    from reslgan.train.gan import train_gan
    from reslgan.train.refine import pretrain_refine

    before = torch.get_num_threads()
    torch.set_num_threads(1)  # tiny models gain nothing from two threads, and lose a lot on a busy machine
    try:
        root = tmp_path_factory.mktemp("eval")
        shards, stores = _tiny_data(root)
        index, stats = shards / "index.parquet", shards / "stats.npz"
        base = {"preset": "ci", "fps": EVAL_FPS}
        refine = pretrain_refine(index, stats, root / "models" / "refine.pt", root / "models" / "refine.log.csv",
                                 root / "models" / "refine_curve.png", base, seed=0, device="cpu")  # fmt: skip
        models = {}
        for variant in ("full", "no_recon", "with_refine"):
            out = root / "models" / f"gan_{variant}.npz"
            models[variant] = train_gan(index, stats, refine, out, out.with_name(f"gan_{variant}.log.csv"),
                                        out.with_name(f"gan_{variant}_curve.png"), base,
                                        variant, seed=0, device="cpu")  # fmt: skip
        cfg = {"gram_iterations": 5, "gram_max_clips": 1, "classifier_epochs": 3, "classifier_steps_per_epoch": 15,
               "sample_gif_methods": ["reslgan"], "sample_gif_styles": 1, "gif_seconds": 1.0,
               "device": "cpu"}  # fmt: skip
        return evaluate(index, stats, stores, models, refine, root / "eval", cfg, seed=0,
                        full_config={"evaluate": cfg, "note": "test"}, progress=False)  # fmt: skip
    finally:
        torch.set_num_threads(before)


@pytest.fixture(scope="session")
def turn_model(shared_mocap: Path, tmp_path_factory) -> Path:
    """A real (ci-sized) model trained on real Bandai-2 walks and turns both ways: neutral, old and tired."""
    bandai = {"neutral": "normal", "old": "elderly", "tired": "exhausted"}
    rows = [{"clip": f"{style}_{kind}_{n}", "action": "turn", "style": style,
             "path": str(shared_mocap / f"styled/bandai2/dataset-2_{kind}_{name}_{n:03d}.bvh")}
            for style, name in bandai.items() for kind in ("walk-turn-left", "walk-turn-right") for n in (1, 2)]
    rows.append({"clip": "neutral_walk_1", "action": "walk", "style": "neutral",
                 "path": str(shared_mocap / "styled/bandai2/dataset-2_walk_normal_001.bvh")})  # fmt: skip
    return _small_model(rows, tmp_path_factory.mktemp("turn_model"), window=120)
