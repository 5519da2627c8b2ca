"""`reslgan add-style`: a new style from a few clips, every known style bit for bit as it was."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest

from reslgan.cli import main
from reslgan.inference.model_file import load_adaptation, load_model_file
from reslgan.mocap import bvh, retarget

BANDAI2 = "styled/bandai2/dataset-2_walk_youthful_00{}.bvh"  # Bandai-Namco data, CC BY-NC 4.0 (non-commercial)


@pytest.fixture(scope="module")
def added(tiny_model: Path, shared_mocap: Path, tmp_path_factory, torch_one_thread) -> tuple[Path, list[Path]]:
    """The tiny model with 'youthful' added from two real clips (a few steps: this checks the mechanics)."""
    from reslgan.train.add_style import add_style

    clips = [shared_mocap / BANDAI2.format(k) for k in (1, 2)]
    out = tmp_path_factory.mktemp("added") / "added.npz"
    add_style(tiny_model, "youthful", clips, out, steps=6, seed=3, progress=False)
    return out, clips


def test_new_style_is_listed_with_its_provenance(tiny_model: Path, added: tuple[Path, list[Path]]) -> None:
    path, clips = added
    before, after = load_model_file(tiny_model)[0], load_model_file(path)[0]
    assert after.styles == [*before.styles, "youthful"]
    info = after.extra["added_styles"]["youthful"]
    assert [c["sha256"] for c in info["clips"]] == [hashlib.sha256(p.read_bytes()).hexdigest() for p in clips]
    assert info["steps"] == 6 and info["seed"] == 3 and info["base_model_sha256"] == hashlib.sha256(
        tiny_model.read_bytes()).hexdigest()  # fmt: skip
    assert 0.3 < after.paces["youthful"] < 3.0 and after.paces["tired"] == before.paces["tired"]
    assert info["init"] == "nearest" and len(info["init_from"]) == 1 and info["init_from"][0] in before.styles
    # still an ordinary model file that can take one more style: D and the neutral windows are kept
    adapt_a, adapt_b = load_adaptation(tiny_model), load_adaptation(path)
    assert np.array_equal(adapt_a.neutral, adapt_b.neutral)
    emb_a, emb_b = adapt_a.discriminator["style_embedding.weight"], adapt_b.discriminator["style_embedding.weight"]
    assert emb_b.shape[0] == emb_a.shape[0] + 1 and np.array_equal(emb_b[:-1], emb_a)


def test_known_styles_unchanged_to_the_bit(tiny_model: Path, added: tuple[Path, list[Path]], shared_mocap: Path,
                                           tmp_path: Path) -> None:  # fmt: skip
    """Same input, same call: every known style's BVH is byte-identical before and after add-style."""
    path, _ = added
    source = shared_mocap / "cmu/mb2010/12_01.bvh"
    before, after = load_model_file(tiny_model), load_model_file(path)
    for name in before[1]:
        if name not in ("style_embedding.weight", "posture_prior"):
            assert np.array_equal(before[1][name], after[1][name]), name
    for style in before[0].styles:
        a, b = tmp_path / f"a_{style}.bvh", tmp_path / f"b_{style}.bvh"
        assert main(["stylize", str(source), "--model", str(tiny_model), "--style", style, "-o", str(a)]) == 0
        assert main(["stylize", str(source), "--model", str(path), "--style", style, "-o", str(b)]) == 0
        assert a.read_bytes() == b.read_bytes(), style


def test_added_style_stylizes_through_every_path(added: tuple[Path, list[Path]], shared_mocap: Path,
                                                 tmp_path: Path) -> None:  # fmt: skip
    """CLI (one file and a batch into old and new styles) and the streamer accept the new style."""
    from reslgan.inference.engine import load_trained
    from reslgan.inference.streaming import CrowdStreamer

    path, _ = added
    source = shared_mocap / "cmu/mb2010/12_01.bvh"
    one = tmp_path / "one.bvh"
    assert main(["stylize", str(source), "--model", str(path), "--style", "youthful", "-o", str(one)]) == 0
    motion = bvh.read(one)
    assert motion.n_frames > 100 and np.isfinite(motion.euler).all()
    assert main(["stylize", str(source), "--model", str(path), "--style", "youthful", "--style", "old",
                 "-o", str(tmp_path / "batch"), "-j", "1"]) == 0  # fmt: skip
    assert sorted(p.parent.name for p in (tmp_path / "batch").rglob("*.bvh")) == ["old", "youthful"]
    model = load_trained(path)
    positions = retarget.load_canonical(source, fps=model.fps).positions
    streamer = CrowdStreamer(model, ["youthful", "tired"])
    out = [streamer.push(np.stack([p, p])) for p in positions[: streamer.latency + 3]]
    final = [f for o in out for f in o[0]]
    assert len(final) >= 3 and all(np.isfinite(f.positions).all() for f in final)


def test_new_rows_start_from_the_known_style_nearest_the_clips_offset() -> None:
    from reslgan.train.add_style import start_styles

    rows = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])  # G's posture rows of 3 known styles
    offset = np.array([0.1, 0.9, 0.2])
    assert start_styles(rows, offset, [0, 1, 2]) == [1]
    assert start_styles(rows, offset, [0, 2]) == [2]  # a style being relearnt (--replace) is no start
    assert start_styles(rows, offset, [0, 1, 2], "mean") == [0, 1, 2]
    assert start_styles(np.zeros((3, 3)), offset, [0, 1, 2]) == [0, 1, 2]  # a model without a prior: the mean
    with pytest.raises(ValueError, match="init must be 'nearest' or 'mean', got 'first'"):
        start_styles(rows, offset, [0, 1], "first")


def test_same_seed_same_weights(tiny_model: Path, shared_mocap: Path, tmp_path: Path, torch_one_thread) -> None:
    from reslgan.train.add_style import add_style

    clip = [shared_mocap / BANDAI2.format(1)]
    for name in ("a", "b"):
        add_style(tiny_model, "youthful", clip, tmp_path / f"{name}.npz", steps=3, seed=1, progress=False)
    a, b = load_model_file(tmp_path / "a.npz")[1], load_model_file(tmp_path / "b.npz")[1]
    assert all(np.array_equal(a[k], b[k]) for k in a)


def test_posture_row_stays_at_the_clips_offset_unless_learnt(tiny_model: Path, shared_mocap: Path, tmp_path: Path,
                                                              torch_one_thread) -> None:  # fmt: skip
    """By default the new posture row is the clips' offset and only the embedding learns; --posture-lr learns it."""
    from reslgan.train.add_style import add_style

    clip = [shared_mocap / BANDAI2.format(1)]
    rows = {}
    for name, posture_lr in (("fixed", 0.0), ("learnt", 1e-2)):
        add_style(tiny_model, "youthful", clip, tmp_path / f"{name}.npz", steps=4, seed=1, posture_lr=posture_lr,
                  progress=False)  # fmt: skip
        record, gen, _ = load_model_file(tmp_path / f"{name}.npz")
        i = record.styles.index("youthful")
        rows[name] = (gen["posture_prior"][i], gen["style_embedding.weight"][i])
        assert record.extra["added_styles"]["youthful"]["posture_lr"] == posture_lr
    # the same start (the clips' offset, seed 1): the fixed row is that start, the learnt one moved from it
    init = add_style(tiny_model, "youthful", clip, tmp_path / "zero.npz", steps=1, seed=1, progress=False)
    start = load_model_file(tmp_path / "zero.npz")[1]["posture_prior"][-1]
    np.testing.assert_array_equal(rows["fixed"][0], start)
    assert np.abs(rows["fixed"][0]).max() > 0.01 and np.abs(rows["learnt"][0] - start).max() > 1e-3
    assert not np.array_equal(rows["fixed"][1], rows["learnt"][1]) and init.steps == 1
    with pytest.raises(ValueError, match="--posture-lr must be >= 0"):
        add_style(tiny_model, "youthful", clip, tmp_path / "bad.npz", steps=1, posture_lr=-1.0, progress=False)


def _short_clip(source: Path, frames: int, out: Path) -> Path:
    motion = bvh.read(source)
    from dataclasses import replace

    bvh.write(replace(motion, euler=motion.euler[:frames], translations=motion.translations[:frames]), out)
    return out


def test_errors_are_one_clear_line(tiny_model: Path, shared_mocap: Path, tmp_path: Path, capsys) -> None:
    clip = shared_mocap / BANDAI2.format(1)
    out = tmp_path / "new.npz"

    def error(*args: str) -> str:
        capsys.readouterr()
        assert main(["add-style", "--model", str(tiny_model), "-o", str(out), "--steps", "2", *args]) == 2
        return capsys.readouterr().err.strip()

    # too little motion: the tiny model's windows are 60 frames (1 s at 60 fps); this clip is 30 frames at 30 fps
    short = _short_clip(clip, 20, tmp_path / "short.bvh")
    msg = error("--name", "sneaky", str(short))
    assert "needs at least one clip of 60 frames (1.00 s at 60 fps)" in msg and "short.bvh" in msg, msg
    assert "already knows style 'old'" in error("--name", "old", str(clip))
    assert "neutral (input) style" in error("--name", "neutral", str(clip))
    broken = tmp_path / "broken.bvh"
    broken.write_text("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n")
    msg = error("--name", "sneaky", str(broken))
    assert msg.startswith(f"error: {broken}:4:"), msg
    assert "No such file or directory" in error("--name", "sneaky", str(tmp_path / "missing.bvh"))
    assert not out.exists()  # nothing half-written


def test_model_without_discriminator_is_refused(tiny_model: Path, shared_mocap: Path, tmp_path: Path) -> None:
    """A model file of the earlier layout (G and R only) says how to get one add-style can use."""
    from reslgan.inference.model_file import save_model
    from reslgan.train.add_style import add_style

    record, gen, ref = load_model_file(tiny_model)
    record.discriminator_config = {}
    old = save_model(tmp_path / "old.npz", record, gen, ref)
    with pytest.raises(ValueError, match="holds no discriminator and neutral windows"):
        add_style(old, "youthful", [shared_mocap / BANDAI2.format(1)], tmp_path / "x.npz", steps=1, progress=False)
