"""The model that ships in the package: pickle-free, its record says where it came from, it stylizes real clips."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from reslgan import release
from reslgan.cli import main
from reslgan.inference import bundled, stylize
from reslgan.inference.model_file import load_adaptable
from reslgan.mocap.retarget import load_canonical

FPS = 60.0


def test_the_bundled_model_is_pickle_free_and_says_what_it_was_trained_on() -> None:
    path = bundled.bundled_model()
    assert path.name == "model.npz" and path.stat().st_size <= 10 * 2**20
    with np.load(path, allow_pickle=False) as z:  # raises on any object array
        assert {"meta", "norm/mean", "norm/std"} <= set(z.files)
    record = bundled.release_record()
    assert set(release.RELEASE_FIELDS) <= set(record)
    assert record["target"] == bundled.RELEASE_TARGET
    assert record["data"]["train_clips"] > 100 and set(record["data"]["clips_per_style"]) >= {"neutral", "old"}
    assert "CC BY-NC 4.0" in record["licence"] and "Bandai" in record["licence"]
    assert len(record["commit"].split("+")[0]) == 40
    assert record["config"]["train"]["preset"] == "default"
    assert load_adaptable(path)[3].neutral.shape[0] > 0  # add-style and --posture drop work on it
    assert stylize.list_styles() == stylize.list_styles(path)
    assert set(stylize.list_styles()) >= {"old", "tired"}


@pytest.mark.shared
def test_every_bundled_style_stylizes_a_real_walk_and_keeps_its_path(shared_mocap: Path, tmp_path: Path) -> None:
    from reslgan.evaluate import metrics

    walk = shared_mocap / "styled/bandai2/dataset-2_walk-turn-left_normal_008.bvh"
    target = stylize.read_input(walk, FPS)[0]
    positions = target.positions
    model = stylize.load_model()
    for style in model.styles:
        out = tmp_path / f"{style}.bvh"
        report = stylize.stylize_file(None, style, walk, out)  # on the walk's own Bandai rig, at its 30 fps
        assert report.frames == target.rig.motion.n_frames
        got = load_canonical(out, "auto", FPS).positions
        end = metrics.trajectory_errors(positions, got, FPS)[1]
        assert end < 1e-3, (style, end)  # the path is the input's (the file's 6 decimals)
        assert report.contacts_kept >= 0.9, (style, report.contacts_kept)


@pytest.mark.shared
def test_the_cli_uses_the_bundled_model_without_model(shared_mocap: Path, tmp_path: Path, capsys) -> None:
    walk = shared_mocap / "styled/bandai1/dataset-1_walk_normal_001.bvh"
    assert main(["stylize", "--list-styles"]) == 0
    listed = capsys.readouterr()
    assert listed.out.split() == stylize.list_styles() and "CC BY-NC 4.0" in listed.err
    assert main(["stylize", "--style", "old", str(walk), "-o", str(tmp_path / "old.bvh")]) == 0
    assert main(["stylize", "--model", str(bundled.bundled_model()), "--style", "old", str(walk), "-o",
                 str(tmp_path / "same.bvh")]) == 0  # fmt: skip
    assert (tmp_path / "old.bvh").read_bytes() == (tmp_path / "same.bvh").read_bytes()


def test_write_release_keeps_the_weights_and_adds_the_record(tiny_model: Path, tmp_path: Path) -> None:
    out = release.write_release(tiny_model, tmp_path / "release.npz", data={"train_clips": 3}, licence="test licence",
                                commit="0" * 40, config={"train": {"preset": "ci"}})  # fmt: skip
    assert bundled.release_record(out) == {"data": {"train_clips": 3}, "licence": "test licence", "commit": "0" * 40,
                                           "config": {"train": {"preset": "ci"}}, "target": bundled.RELEASE_TARGET}
    before, after = load_adaptable(tiny_model), load_adaptable(out)
    for a, b in zip(before[1:3], after[1:3], strict=True):
        assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    np.testing.assert_array_equal(before[3].neutral, after[3].neutral)
    assert bundled.release_record(tiny_model) == {}


def test_a_missing_bundled_model_says_what_to_do(monkeypatch, tmp_path: Path) -> None:
    monkeypatch.setattr(bundled, "BUNDLED_NAME", "absent.npz")
    with pytest.raises(FileNotFoundError, match=r"absent\.npz: this reslgan install has no bundled model; give a "
                                                r"model file with --model FILE"):  # fmt: skip
        bundled.resolve_model(None)
    assert bundled.resolve_model(tmp_path / "x.npz") == tmp_path / "x.npz"
