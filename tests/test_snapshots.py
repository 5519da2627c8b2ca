"""G's snapshot selection: a run keeps its model every gan.select_every steps, and the model file it publishes is,
bit for bit, the latest snapshot whose worst style the judges rate within a tolerance of the best, on the val and
train splits' neutral walks."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from reslgan.data.shards import load_index
from reslgan.evaluate.snapshots import Rating, choose, select_snapshot, selection_inputs, train_selected, val_inputs
from reslgan.inference.model_file import load_adaptable, load_model_file
from reslgan.train import checkpoint as ck
from reslgan.train.gan import snapshot_steps


def test_snapshot_steps() -> None:
    assert snapshot_steps(1200, 100, 0.4) == [500, 600, 700, 800, 900, 1000, 1100, 1200]
    assert snapshot_steps(10, 5, 0.4) == [5, 10]
    assert snapshot_steps(10, 5, 1.0) == [10]  # the last step is always a candidate
    assert snapshot_steps(1200, 0, 0.4) == []  # off: the last step is published as it is


def test_choose_takes_the_latest_snapshot_whose_worst_style_is_near_the_best() -> None:
    def rated(step: int, old: float, tired: float) -> Rating:  # per style: [style judge, pose-only judge]
        return Rating(step, (old + tired) / 2, (old + tired) / 2, 0.5, {"old": [old, old], "tired": [tired, tired]})

    a, b, c, d = rated(5, 0.90, 1.0), rated(10, 0.80, 1.0), rated(15, 0.50, 1.0), rated(20, 0.86, 0.88)
    assert a.worst == 0.90 and d.worst == 0.86 and c.style == 0.75
    assert choose([a, b, c], 0.05) is a  # b's old is 0.10 below a's, c's better mean does not count
    assert choose([a, b, c, d], 0.05) is d  # 0.86 is within 0.05 of 0.90: the later step
    assert choose([a, b, c, d], 0.0) is a
    assert choose([a, b, c, d], 1.0) is d
    assert Rating(1, 0.5, 0.7, 0.5, {}).worst == pytest.approx(0.6)  # no styles: the mean share
    with pytest.raises(ValueError, match="no snapshot ratings"):
        choose([], 0.05)


@pytest.fixture(scope="module")
def run(evaluated: Path, tmp_path_factory) -> Path:
    """A 6-step GAN run on the evaluation fixture's data that keeps its model at steps 2, 4 and 6."""
    from reslgan.train.gan import train_gan

    root, out = evaluated.parent, tmp_path_factory.mktemp("run") / "gan_full.npz"
    cfg = {"preset": "ci", "fps": 30.0, "gan": {"epochs": 3, "select_every": 2, "select_from": 0.0}}
    return train_gan(root / "shards" / "index.parquet", root / "shards" / "stats.npz", root / "models" / "refine.pt",
                     out, out.with_suffix(".csv"), out.with_suffix(".png"), cfg, "full", 0, "cpu")  # fmt: skip


def _copy_run(run: Path, tmp_path: Path) -> Path:
    """The run's model file and its folder, copied so the test may rewrite them."""
    shutil.copytree(ck.checkpoint_dir(run), tmp_path / "gan_full.ckpt")
    shutil.copy(run, tmp_path / "gan_full.npz")
    return tmp_path / "gan_full.npz"


def test_a_run_keeps_its_snapshots_and_the_last_is_the_model(run: Path) -> None:
    record, gen, _ = load_model_file(run)
    assert record.extra["snapshot_steps"] == [2, 4, 6] and record.extra["snapshot_step"] == 6
    last = load_adaptable(ck.snapshot_path(ck.checkpoint_dir(run), 6))
    assert last[0].extra["snapshot_step"] == 6
    assert all(np.array_equal(gen[k], last[1][k]) for k in gen)
    first = load_model_file(ck.snapshot_path(ck.checkpoint_dir(run), 2))[1]
    assert any(not np.array_equal(gen[k], first[k]) for k in gen)  # another point of the run


def test_select_publishes_the_best_rated_snapshot_bit_for_bit(evaluated: Path, run: Path, tmp_path: Path) -> None:
    root = evaluated.parent
    model = _copy_run(run, tmp_path)
    index, stores, judges = root / "shards" / "index.parquet", [root / "store.h5"], evaluated / "classifiers"
    table = load_index(index)
    dropped = 0
    for split in ("train", "val", "test"):  # each split's neutral walks (all its neutral clips when it has none)
        mine = (table["split"] == split) & (table["style"] == "neutral")
        walks = set(table["clip"][mine & (table["action"] == "walk")].tolist())
        expected = sorted(walks or set(table["clip"][mine].tolist()))
        assert [c.name for c in val_inputs(index, stores, "neutral", split)] == expected
        dropped += len(set(table["clip"][mine & (table["action"] == "run")].tolist())) if walks else 0
    assert dropped  # runs were there and were left out
    names = [c.name for c in selection_inputs(index, stores, "neutral", ["val", "train"])]
    assert names == [c.name for s in ("val", "train") for c in val_inputs(index, stores, "neutral", s)]
    with pytest.raises(ValueError, match="never selected on the test split"):
        selection_inputs(index, stores, "neutral", ["val", "test"])
    selection = select_snapshot(model, index, stores, judges)
    ratings = selection["ratings"]
    assert [r["step"] for r in ratings] == [2, 4, 6] and selection["inputs"] == len(names)
    for r in ratings:  # shares of inputs x the model's two styles (tired, zombie)
        assert 0.0 <= r["style"] <= 1.0 and 0.0 <= r["style_pose"] <= 1.0 and set(r["per_style"]) == {"tired", "zombie"}
        assert r["style"] == pytest.approx(np.mean([v[0] for v in r["per_style"].values()]))
    best = choose([Rating(**r) for r in ratings], 0.05)
    assert selection["chosen_step"] == best.step and selection["splits"] == ["val", "train"]
    record, gen, ref, adapt = load_adaptable(model)
    snap = load_adaptable(ck.snapshot_path(ck.checkpoint_dir(model), best.step))
    assert record.extra["selection"] == selection and record.extra["snapshot_step"] == best.step
    for mine, theirs in ((gen, snap[1]), (ref, snap[2]), (adapt.discriminator, snap[3].discriminator)):
        assert mine.keys() == theirs.keys() and all(np.array_equal(mine[k], theirs[k]) for k in mine)
    # a second selection rates the same snapshots the same way (it never rates the published file itself)
    again = select_snapshot(model, index, stores, judges)
    assert again == selection


def test_select_refuses_missing_snapshots_and_other_fps_judges(evaluated: Path, run: Path, tmp_path: Path) -> None:
    import json

    root = evaluated.parent
    model = _copy_run(run, tmp_path)
    index, stores = root / "shards" / "index.parquet", [root / "store.h5"]
    other = tmp_path / "judges_60"
    shutil.copytree(evaluated / "classifiers", other)
    meta = json.loads((other / "judges.json").read_text())
    (other / "judges.json").write_text(json.dumps({**meta, "fps": 60.0}))
    with pytest.raises(ValueError, match="judges cut at 60 fps, the model runs at 30 fps"):
        select_snapshot(model, index, stores, other)
    ck.snapshot_path(ck.checkpoint_dir(model), 4).unlink()
    with pytest.raises(ValueError, match=r"gan_full.npz: the run's snapshots .*snapshot_000000004.npz.* are missing"):
        select_snapshot(model, index, stores, evaluated / "classifiers")


def test_without_val_inputs_the_last_step_is_kept(evaluated: Path, run: Path, tmp_path: Path, monkeypatch) -> None:
    from reslgan.evaluate import snapshots

    root = evaluated.parent
    model = _copy_run(run, tmp_path)
    monkeypatch.setattr(snapshots, "val_inputs", lambda *args: [])
    index, stores = root / "shards" / "index.parquet", [root / "store.h5"]
    selection = select_snapshot(model, index, stores, evaluated / "classifiers")
    assert selection["chosen_step"] == 6 and selection["inputs"] == 0 and "the last step is kept" in selection["note"]
    assert load_model_file(model)[0].extra["selection"] == selection


def test_without_judges_the_run_must_keep_no_snapshots(evaluated: Path, tmp_path: Path) -> None:
    root = evaluated.parent
    shards, models = root / "shards", root / "models"
    args = (shards / "index.parquet", shards / "stats.npz", models / "refine.pt")
    outs = (tmp_path / "g.npz", tmp_path / "g.csv", tmp_path / "g.png")
    cfg = {"preset": "ci", "fps": 30.0, "gan": {"max_steps": 4}}
    with pytest.raises(ValueError, match="gan.select_every > 0 needs the judges"):
        train_selected(*args, *outs, cfg, "full", 0, stores=[], judges_dir=None, device="cpu")
    assert not outs[0].exists()  # refused before any training
    off = {**cfg, "gan": {"max_steps": 4, "select_every": 0}}
    out = train_selected(*args, *outs, off, "full", 0, stores=[], judges_dir=None, device="cpu")
    assert load_model_file(out)[0].extra["snapshot_steps"] == []
    assert not list(ck.checkpoint_dir(out).glob("snapshot_*.npz"))
