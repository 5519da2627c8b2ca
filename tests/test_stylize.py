"""Stylization end to end on real BVH files, its error messages, the foot-contact fix and the preview."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from reslgan.data import features
from reslgan.evaluate import metrics
from reslgan.inference import batch, footfix, stylize
from reslgan.inference.options import StylizeOptions
from reslgan.mocap import bvh
from reslgan.mocap.kinematics import motion_positions
from reslgan.mocap.skeleton import CANONICAL, CANONICAL_NAMES

FPS = 60.0
CMU_WALK = "cmu/mb2010/12_01.bvh"
BANDAI_WALK = "styled/bandai1/dataset-1_walk_normal_001.bvh"


pytestmark = pytest.mark.usefixtures("torch_one_thread")


def _untrained_model_file(path: Path, styles: list[str]) -> Path:
    """A model file in the exact format of ``reslgan.train.models`` (untrained weights), without shared data."""
    from reslgan.train.models import Generator, GeneratorConfig, RefineConfig, RefineNet, save_trained

    torch.manual_seed(0)
    gen_cfg, ref_cfg = GeneratorConfig(enc_hidden=16, hidden=16), RefineConfig(channels=(8, 8))
    meta = {"styles": styles, "neutral": "neutral", "mean": [0.0] * 66, "std": [1.0] * 66,
            "generator_config": gen_cfg.to_dict(), "refine_config": ref_cfg.to_dict(), "variant": "full",
            "fps": FPS, "refine_window": 32, "refine_hop": 16}  # fmt: skip
    save_trained(path, Generator(len(styles), gen_cfg), RefineNet(ref_cfg), meta)
    return path


# ------------------------------------------------------------------------------------------ stylize_file


@pytest.mark.shared
@pytest.mark.parametrize("relpath", [CMU_WALK, BANDAI_WALK])
def test_stylize_file_writes_canonical_bvh(tiny_model: Path, shared_mocap: Path, tmp_path: Path, relpath: str) -> None:
    model = stylize.load_model(tiny_model)
    src = shared_mocap / relpath
    out = tmp_path / "out" / "styled.bvh"
    canonical = StylizeOptions(fix_feet=True, rig="canonical")
    report = stylize.stylize_file(tiny_model, "tired", src, out, canonical, model=model)

    target, dropped = stylize.read_input(src, FPS)
    assert dropped == relpath.startswith("cmu/")  # Hahne's CMU release has a T-pose frame 0, Bandai has none
    motion = bvh.read(out)
    assert motion.skeleton.names == CANONICAL_NAMES
    assert motion.n_frames == report.frames == len(target.positions)
    assert motion.fps == pytest.approx(FPS, rel=1e-5)
    # Read back and FK: canonical bone lengths, and exactly the motion stylize_positions gives (evaluation's path).
    read_back = motion_positions(motion)
    np.testing.assert_allclose(features.bone_lengths(read_back), np.broadcast_to(CANONICAL.bone_lengths()[1:],
                               (motion.n_frames, 20)), atol=1e-6)  # fmt: skip
    expected = stylize.stylize_positions(model, target.positions, FPS, "tired", options=StylizeOptions(fix_feet=True))
    assert np.abs(read_back - expected).max() < 1e-3
    # Report: raw output has real bone errors (a 10-step model), the export none; skating figures are ratios.
    assert report.raw_bone_error_m > 1e-4
    # The exported clip's bones are canonical by construction (the FK the report no longer does per file).
    clip = stylize.stylize_clip(model, target.positions, FPS, "tired", options=StylizeOptions(fix_feet=True))
    assert stylize.bone_length_error(motion_positions(clip.motion(FPS))) < 1e-9
    assert report.frames == len(expected) and report.fps == FPS and report.seconds > 0
    assert 0.0 <= report.skating_after <= 1.0 and 0.0 <= report.skating_before <= 1.0
    assert report.contacts_kept == features.contacts_kept(clip.input, clip.final, FPS) and report.contacts_kept > 0.5
    assert "tired" in report.summary() and str(out) in report.summary()
    assert f"feet planted where the input's are: {report.contacts_kept:.1%}" in report.summary()


@pytest.mark.shared
def test_styles_differ_and_output_rate(tiny_model: Path, shared_mocap: Path, tmp_path: Path) -> None:
    model = stylize.load_model(tiny_model)
    assert stylize.list_styles(tiny_model) == ["old", "tired"]
    target, _ = stylize.read_input(shared_mocap / CMU_WALK, FPS)
    tired = stylize.stylize_positions(model, target.positions, FPS, "tired")
    old = stylize.stylize_positions(model, target.positions, FPS, "old")
    assert tired.shape == old.shape == target.positions.shape
    assert np.abs(tired - old).max() > 1e-3  # metres: the style embedding changes the output
    # The root starts where the input's does (decode from the input's root start).
    np.testing.assert_allclose(tired[0, 0, [0, 2]], target.positions[0, 0, [0, 2]], atol=0.05)
    raw = stylize.stylize_positions(model, target.positions, FPS, "tired", canonical=False)
    assert stylize.bone_length_error(raw) > stylize.bone_length_error(tired) + 1e-4
    # fps: the output's rate (the model itself runs at 60)
    report = stylize.stylize_file(tiny_model, "old", shared_mocap / CMU_WALK, tmp_path / "o30.bvh",
                                  StylizeOptions(fps=30.0), model=model)  # fmt: skip
    assert report.frames == bvh.read(tmp_path / "o30.bvh").n_frames == (len(target.positions) - 1) // 2 + 1


@pytest.mark.shared
def test_preview_gif(tiny_model: Path, shared_mocap: Path, tmp_path: Path) -> None:
    from PIL import Image

    report = stylize.stylize_file(tiny_model, "old", shared_mocap / CMU_WALK, tmp_path / "o.bvh",
                                  preview=tmp_path / "o.gif")  # fmt: skip
    assert report.previews[0] == str(tmp_path / "o.gif")
    with Image.open(tmp_path / "o.gif") as gif:
        shown = len(stylize.read_input(shared_mocap / CMU_WALK, FPS)[0].positions)  # the canonical clip at 60 fps
        assert gif.n_frames == int(np.ceil(shown / 4))  # 60 fps shown at 15 fps
        assert gif.size[0] > gif.size[1] > 200
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temp files left


# -------------------------------------------------------------------------------------------- bad inputs


def test_unknown_style_lists_known_styles(tmp_path: Path) -> None:
    model = _untrained_model_file(tmp_path / "m.npz", ["old", "tired"])
    assert stylize.list_styles(model) == ["old", "tired"]
    with pytest.raises(ValueError, match=r"unknown style 'zombie'.*old, tired"):
        stylize.stylize_file(model, "zombie", tmp_path / "missing.bvh", tmp_path / "o.bvh")  # style checked first


def test_stylize_features_shapes_and_styles(tmp_path: Path) -> None:
    model = stylize.load_model(_untrained_model_file(tmp_path / "m.npz", ["old", "tired"]))
    feats = np.random.default_rng(0).normal(size=(50, 66))
    out = stylize.stylize_features(model, feats, "tired")
    assert out.shape == (50, 66) and out.dtype == np.float64 and np.isfinite(out).all()
    assert np.abs(out - stylize.stylize_features(model, feats, "old")).max() > 1e-6
    with pytest.raises(ValueError, match="unknown style 'happy'"):
        stylize.stylize_features(model, feats, "happy")


def test_not_a_model_file(tmp_path: Path) -> None:
    junk = tmp_path / "junk.pt"
    junk.write_text("this is not a model\n")
    with pytest.raises(ValueError, match=r"junk\.pt.*model file"):
        stylize.list_styles(junk)
    with pytest.raises(ValueError, match="is a folder"):
        stylize.stylize_file(tmp_path, "old", tmp_path / "x.bvh", tmp_path / "o.bvh")
    from reslgan.train.models import RefineConfig, RefineNet, save_refine

    save_refine(tmp_path / "refine.pt", RefineNet(RefineConfig(channels=(8,))), {})
    with pytest.raises(ValueError, match=r"refine\.pt.*reslgan-gan-v1"):
        stylize.list_styles(tmp_path / "refine.pt")


def test_bad_preview_path_fails_before_any_work(tmp_path: Path) -> None:
    from reslgan.inference.preview import write_preview

    model = _untrained_model_file(tmp_path / "m.npz", ["old"])
    with pytest.raises(ValueError, match=r"o\.png: preview must end in \.gif or \.mp4"):
        stylize.stylize_file(model, "old", tmp_path / "missing.bvh", tmp_path / "o.bvh", preview=tmp_path / "o.png")
    still = np.zeros((3, 21, 3))
    with pytest.raises(ValueError, match="output positions must be"):
        write_preview(still, still[:, :20], FPS, tmp_path / "p.gif")
    with pytest.raises(ValueError, match="NaN"):
        write_preview(still, still * np.nan, FPS, tmp_path / "p.gif")
    assert not list(tmp_path.glob("*.gif"))


def test_a_preview_without_matplotlib_says_what_to_install_before_any_work(tmp_path: Path, monkeypatch) -> None:
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "matplotlib" else real(name, *a))
    model = _untrained_model_file(tmp_path / "m.npz", ["old"])
    with pytest.raises(ValueError, match=r"o\.gif: a preview needs matplotlib, which this install lacks: pip install "
                                         r"matplotlib"):  # fmt: skip
        stylize.stylize_file(model, "old", tmp_path / "missing.bvh", tmp_path / "o.bvh", preview=tmp_path / "o.gif")
    assert not (tmp_path / "o.bvh").exists()


def test_broken_bvh_raises_bvherror(tmp_path: Path) -> None:
    model = _untrained_model_file(tmp_path / "m.npz", ["old"])
    broken = tmp_path / "broken.bvh"
    broken.write_text("HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0\n")
    with pytest.raises(bvh.BVHError) as info:
        stylize.stylize_file(model, "old", broken, tmp_path / "o.bvh")
    assert info.value.path == str(broken)
    assert not (tmp_path / "o.bvh").exists()


# ------------------------------------------------------------------------------------------- foot fix


def _standing_sway(t_frames: int = 240, knee_deg: float = 40.0) -> np.ndarray:
    """Canonical positions of a person standing still (knees bent ``knee_deg``, feet flat) swaying the arms."""
    from scipy.spatial.transform import Rotation

    from reslgan.mocap.kinematics import forward_kinematics

    t = np.arange(t_frames) / FPS
    quats = np.tile([0.0, 0.0, 0.0, 1.0], (t_frames, 21, 1))
    for hip, knee, ankle in ((1, 2, 3), (5, 6, 7)):
        quats[:, hip] = Rotation.from_euler("x", np.full((t_frames, 1), -knee_deg / 2), degrees=True).as_quat()
        quats[:, knee] = Rotation.from_euler("x", np.full((t_frames, 1), knee_deg), degrees=True).as_quat()
        quats[:, ankle] = Rotation.from_euler("x", np.full((t_frames, 1), -knee_deg / 2), degrees=True).as_quat()
    quats[:, 13] = Rotation.from_euler("z", (-60 + 20 * np.sin(2 * np.pi * t))[:, None], degrees=True).as_quat()
    trans = np.broadcast_to(CANONICAL.offsets, (t_frames, 21, 3)).copy()
    pos, _ = forward_kinematics(CANONICAL, quats, trans)
    pos[..., 1] -= pos[:, [4, 8], 1].min()  # toes on the floor
    return pos


def _slide(positions: np.ndarray, amplitude: float = 0.04, hz: float = 3.0) -> np.ndarray:
    """The whole body slid back and forth along x (what a skating network output looks like)."""
    t = np.arange(len(positions)) / FPS
    out = positions.copy()
    out[..., 0] += amplitude * np.sin(2 * np.pi * hz * t)[:, None]
    return out


def test_two_bone_ik_reaches_and_keeps_lengths() -> None:
    rng = np.random.default_rng(0)
    hip = rng.normal(size=(50, 3))
    knee = hip + [0.0, -0.35, 0.2]
    ankle = knee + [0.0, -0.35, -0.2]  # 0.70 m from the hip, reach 0.806 m
    target = ankle + rng.uniform(-0.05, 0.05, size=(50, 3))
    new_knee, new_ankle = footfix.two_bone_ik(hip, knee, ankle, target)
    np.testing.assert_allclose(new_ankle, target, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(new_knee - hip, axis=1), np.linalg.norm(knee - hip, axis=1), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(new_ankle - new_knee, axis=1), np.linalg.norm(ankle - knee, axis=1),
                               atol=1e-12)  # fmt: skip
    # knee keeps bending forward (+z side of the hip-ankle line)
    assert np.all((new_knee - 0.5 * (hip + new_ankle))[:, 2] > 0)
    # out of reach: the leg straightens towards the target, lengths still exact
    far_knee, far_ankle = footfix.two_bone_ik(hip, knee, ankle, hip + [0.0, -2.0, 0.0])
    np.testing.assert_allclose(np.linalg.norm(far_ankle - hip, axis=1), 2 * np.linalg.norm([0.35, 0.2]), atol=1e-5)
    np.testing.assert_allclose(far_ankle[:, [0, 2]], hip[:, [0, 2]], atol=1e-9)


def test_fix_foot_contacts_on_constructed_skating() -> None:
    clean = _standing_sway()
    contacts = features.foot_contacts(clean, FPS)
    assert contacts.mean() > 0.9  # standing: feet planted throughout
    sliding = _slide(clean)
    before = features.skating(sliding, FPS)[0]
    fixed = footfix.fix_foot_contacts(sliding, contacts, FPS)
    after = features.skating(fixed, FPS)[0]
    assert before > 0.5 and after < 0.05
    np.testing.assert_allclose(features.bone_lengths(fixed), features.bone_lengths(sliding), atol=1e-9)
    moved = [2, 3, 4, 6, 7, 8]  # knees, ankles, toes; hip joints and everything above stay
    others = [j for j in range(21) if j not in moved]
    np.testing.assert_array_equal(fixed[:, others], sliding[:, others])
    # the planted toes stay within a millimetre of where they started
    assert np.abs(fixed[:, [4, 8]][:, :, [0, 2]] - fixed[:1, [4, 8]][:, :, [0, 2]]).max() < 1e-3


def test_the_pin_holds_a_drifting_foot_at_the_middle_of_its_drift() -> None:
    """A network's planted foot drifts through its stance (G's walks: 2-3 cm forward). The pin holds it where it
    stood on average over the contact, not where the contact began, so the fix moves the leg by half the drift at
    most and not at all on average: a pin at the start pulled every stance foot 2.5 cm back, straightened the
    knee, and an old walk read as neutral (docs/results.md, "Tried and dropped")."""
    clean = _standing_sway()
    contacts = features.foot_contacts(clean, FPS)
    drift = clean.copy()
    drift[..., 2] += np.linspace(0.0, 0.06, len(clean))[:, None]  # the whole body drifts 6 cm forward
    fixed = footfix.fix_foot_contacts(drift, contacts, FPS)
    moved = fixed[:, [3, 4, 7, 8], 2] - drift[:, [3, 4, 7, 8], 2]
    assert np.abs(moved).max() == pytest.approx(0.03, abs=1e-3)
    assert np.abs(moved.mean()) < 1e-3
    held = drift[:, [3, 4, 7, 8], 2].mean(0)
    np.testing.assert_allclose(fixed[:, [3, 4, 7, 8], 2], np.broadcast_to(held, moved.shape), atol=1e-3)


def test_fix_foot_contacts_sets_a_hovering_planted_foot_down_on_the_inputs_floor() -> None:
    """A network output whose right foot hovers 7 cm above the floor while the input's stands (what G did to a
    CMU performer's right leg): with the input as reference the planted joints come down to within the margin of
    the input's heights, so the output's foot is in contact where the input's is; without it they stay up."""
    clean = _standing_sway()
    contacts = features.foot_contacts(clean, FPS)
    hover = clean.copy()
    knee, ankle = footfix.two_bone_ik(clean[:, 5], clean[:, 6], clean[:, 7], clean[:, 7] + [0.0, 0.07, 0.0])
    hover[:, 6], hover[:, 7], hover[:, 8] = knee, ankle, clean[:, 8] + (ankle - clean[:, 7])
    floor = (clean[:, 3, 1].min(), clean[:, 4, 1].min())
    assert features.foot_contacts(hover, FPS, rest_heights=floor)[:, 2:].max() == 0  # the right foot never stands
    fixed = footfix.fix_foot_contacts(hover, contacts, FPS, reference=clean)
    # the input's heights, up to the margin left alone (1 cm)
    np.testing.assert_allclose(fixed[:, [7, 8], 1] - clean[:, [7, 8], 1], footfix.LIFT_MARGIN_M, atol=1e-6)
    np.testing.assert_allclose(features.bone_lengths(fixed), features.bone_lengths(hover), atol=1e-9)
    np.testing.assert_array_equal(features.foot_contacts(fixed, FPS), contacts)
    assert metrics.contacts_kept(clean, hover, FPS) == pytest.approx(0.5, abs=0.01)  # one foot of two stands
    assert metrics.contacts_kept(clean, fixed, FPS) == 1.0
    # a foot 5 mm above the input's, within the margin, keeps its height
    knee, ankle = footfix.two_bone_ik(clean[:, 5], clean[:, 6], clean[:, 7], clean[:, 7] + [0.0, 0.005, 0.0])
    near = clean.copy()
    near[:, 6], near[:, 7], near[:, 8] = knee, ankle, clean[:, 8] + (ankle - clean[:, 7])
    kept = footfix.fix_foot_contacts(near, contacts, FPS, reference=clean)
    np.testing.assert_allclose(kept[:, [7, 8], 1], near[:, [7, 8], 1], atol=1e-9)
    frozen = footfix.fix_foot_contacts(hover, contacts, FPS)  # no reference: only horizontal pins
    np.testing.assert_allclose(frozen[:, [7, 8], 1] - clean[:, [7, 8], 1], 0.07, atol=1e-3)


def test_a_planted_foot_that_lifts_early_is_held_within_two_centimetres_of_the_inputs_floor() -> None:
    """G's foot leaves the floor before the input's does at the end of a stance (seed 2, active, a Bandai-2 walk:
    3 cm early, then it touched down once more). The fix holds it, on every frame of the contact, within
    ``HEIGHT_BAND_M`` of the input's height plus the segment's constant drop; a lift within the band is kept."""
    clean = _standing_sway()
    contacts = np.ones((len(clean), 4))
    contacts[120:, 2:] = 0  # the input's right foot is planted for the first 2 s
    lift = np.zeros(len(clean))
    lift[100:] = np.minimum(np.arange(len(clean) - 100) * 0.002, 0.08)  # G lifts it from frame 100: 3.8 cm by 119
    early = clean.copy()
    knee, ankle = footfix.two_bone_ik(clean[:, 5], clean[:, 6], clean[:, 7], clean[:, 7] + lift[:, None] * [0, 1, 0])
    early[:, 6], early[:, 7], early[:, 8] = knee, ankle, clean[:, 8] + (ankle - clean[:, 7])
    fixed = footfix.fix_foot_contacts(early, contacts, FPS, reference=clean)
    above = fixed[:120, [7, 8], 1] - clean[:120, [7, 8], 1]
    assert above.max() == pytest.approx(footfix.HEIGHT_BAND_M, abs=1e-6)  # 3.8 cm lifted, 2 cm left
    np.testing.assert_allclose(above[:110], early[:110, [7, 8], 1] - clean[:110, [7, 8], 1], atol=1e-9)
    np.testing.assert_allclose(features.bone_lengths(fixed), features.bone_lengths(early), atol=1e-9)
    np.testing.assert_allclose(fixed[135:], early[135:], atol=1e-12)  # past the 0.2-s ramp the swing is G's own


def test_a_planted_foot_pressed_under_the_inputs_floor_is_lifted_onto_it() -> None:
    """G pressed planted toes 1-2 cm under the input's floor (seed 0, active and tired walks); the output's own floor
    estimate sank with them and a toe rising at the end of a stance read as a second touch-down. Within the
    1-cm margin a foot above the input's is left alone, but a foot under the floor is lifted onto it."""
    clean = _standing_sway()
    contacts = features.foot_contacts(clean, FPS)
    sunk = clean.copy()
    knee, ankle = footfix.two_bone_ik(clean[:, 5], clean[:, 6], clean[:, 7], clean[:, 7] + [0.0, -0.015, 0.0])
    sunk[:, 6], sunk[:, 7], sunk[:, 8] = knee, ankle, clean[:, 8] + (ankle - clean[:, 7])
    fixed = footfix.fix_foot_contacts(sunk, contacts, FPS, reference=clean)
    np.testing.assert_allclose(fixed[:, [7, 8], 1], clean[:, [7, 8], 1], atol=1e-9)  # on the floor exactly
    np.testing.assert_allclose(fixed[:, :5], sunk[:, :5], atol=1e-12)  # the left foot was on it already
    np.testing.assert_allclose(features.bone_lengths(fixed), features.bone_lengths(sunk), atol=1e-9)
    assert features.estimate_floor(fixed) == pytest.approx(features.estimate_floor(clean), abs=1e-9)
    under = footfix.fix_foot_contacts(sunk, contacts, FPS, reference=clean, above_floor=False)
    np.testing.assert_allclose(under[:, [7, 8], 1] - clean[:, [7, 8], 1], -footfix.LIFT_MARGIN_M, atol=1e-9)
    assert features.estimate_floor(under) == pytest.approx(features.estimate_floor(clean) - 0.01, abs=1e-6)


def _step_right_foot(clean: np.ndarray, peak_m: float, start: int = 90, frames: int = 24) -> np.ndarray:
    """``clean`` with its right foot taking one 15-cm step forward over ``frames`` (0.4 s), lifted ``peak_m`` at
    mid-swing."""
    phase = np.clip((np.arange(len(clean)) - start) / frames, 0.0, 1.0)
    move = np.stack([0 * phase, peak_m * np.sin(np.pi * phase) ** 2,
                     0.15 * (phase - np.sin(2 * np.pi * phase) / (2 * np.pi))], axis=1)  # fmt: skip
    out = clean.copy()
    knee, ankle = footfix.two_bone_ik(clean[:, 5], clean[:, 6], clean[:, 7], clean[:, 7] + move)
    out[:, 6], out[:, 7], out[:, 8] = knee, ankle, clean[:, 8] + (ankle - clean[:, 7])
    return out


def test_a_swing_foot_lower_than_the_inputs_is_lifted_to_it() -> None:
    """G swung feet lower than the input's beside a touch-down (old shuffles; runs 2-4 cm lower): a toe low and fast
    where the input's is lifted counts as sliding, and no pin holds it since the input's foot is not planted
    there. Where no contact holds it fully, a swing ankle or toe near the floor is lifted to the input's height;
    one swung higher than the input's is left as it is."""
    step = _step_right_foot(_standing_sway(), 0.06)
    contacts = features.foot_contacts(step, FPS)
    assert contacts[99:106, 2:].max() == 0  # the input's right foot is off the floor mid-swing
    low, high = _step_right_foot(_standing_sway(), 0.01), _step_right_foot(_standing_sway(), 0.12)
    fixed = footfix.fix_foot_contacts(low, contacts, FPS, reference=step)
    kept = footfix.fix_foot_contacts(low, contacts, FPS, reference=step, swing_margin_m=None)
    free = footfix.segment_weights(contacts[:, 3], int(round(0.2 * FPS))).weights < 1
    assert free.sum() >= 8
    # where no contact holds the toe, it stands no lower than the input's (within 2 mm of a 5-cm lift)
    assert (fixed[free, 8, 1] - step[free, 8, 1]).min() > -2e-3
    assert (step[free, 8, 1] - kept[free, 8, 1]).max() > 0.02  # without the rule: 2 cm lower
    floor = features.clip_rest_heights(step)[1]
    skating = [features.skating(p, FPS, floor=floor)[0] for p in (step, kept, fixed)]
    assert skating[1] > 0.04 and skating[2] == pytest.approx(skating[0], abs=1e-9)  # slid on the floor: the input's
    np.testing.assert_allclose(features.bone_lengths(fixed), features.bone_lengths(low), atol=1e-9)
    np.testing.assert_array_equal(fixed[:, :6], kept[:, :6])  # the left leg and the body are not touched
    # a swing higher than the input's is G's own
    with_rule = footfix.fix_foot_contacts(high, contacts, FPS, reference=step)
    without = footfix.fix_foot_contacts(high, contacts, FPS, reference=step, swing_margin_m=None)
    np.testing.assert_allclose(with_rule[free], without[free], atol=1e-12)


def _knee_angles(positions: np.ndarray) -> np.ndarray:
    """(T, 2) hip-knee-ankle angle (degrees) of the left and right leg."""
    out = []
    for hip, knee, ankle in ((1, 2, 3), (5, 6, 7)):
        a, b = positions[:, hip] - positions[:, knee], positions[:, ankle] - positions[:, knee]
        cos = (a * b).sum(-1) / np.linalg.norm(a, axis=-1) / np.linalg.norm(b, axis=-1)
        out.append(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
    return np.stack(out, axis=1)


def test_soft_reach_eases_into_the_last_stretch_of_a_legs_reach() -> None:
    """Soft IK: a target within reach short of the last ``soft_m`` is left alone; one at (or past) full reach is
    granted ``full - soft_m / e`` (1.47 cm short for 4 cm); a target is never brought closer than the leg's own
    ankle."""
    hip = np.zeros((3, 3))
    knee = np.array([[0.0, -0.30, 0.15]] * 3)
    ankle = knee + [0.0, -0.40, -0.15]
    full = np.linalg.norm(knee - hip, axis=1) + np.linalg.norm(ankle - knee, axis=1)
    own = np.linalg.norm(ankle - hip, axis=1)
    assert own[0] < full[0] - 0.04  # the leg's own reach is outside the soft stretch
    targets = np.array([[0.0, -(full[0] - 0.05), 0.0], [0.0, -full[0], 0.0], [0.0, -(full[0] + 0.10), 0.0]])
    granted = footfix.soft_reach(hip, knee, ankle, targets, 0.04)
    np.testing.assert_allclose(granted[0], targets[0], atol=1e-12)
    np.testing.assert_allclose(-granted[1, 1], full[1] - 0.04 * np.exp(-1.0), atol=1e-12)
    np.testing.assert_allclose(-granted[2, 1], full[2] - 0.04 * np.exp(-3.5), atol=1e-12)  # never full reach
    np.testing.assert_array_equal(footfix.soft_reach(hip, knee, ankle, targets, 0.0), targets)
    knee, straight = np.array([[0.0, -0.35, 0.02]] * 3), np.array([[0.0, -0.78, 0.0]] * 3)  # 1.1 mm from full
    np.testing.assert_allclose(footfix.soft_reach(hip, knee, straight, straight + [0.0, -0.02, 0.0], 0.04),
                               straight, atol=1e-12)  # fmt: skip


def test_lowering_a_nearly_straight_stance_leg_keeps_its_knee_bend() -> None:
    """G stood a tired walk's stance leg higher than the input's with the knee nearly straight. Lowering the foot
    its last centimetre with a hard IK straightened the knee and swung it 4-5 cm (seed 1, CMU 12_01 into tired read
    as neutral); the soft reach keeps the bend: the ankle stays up, the toe turns down onto the input's floor (within
    the margin), and the foot is planted where the input's is."""
    clean = _standing_sway(knee_deg=20.0)
    contacts = features.foot_contacts(clean, FPS)
    assert contacts.min() == 1.0
    raised = clean.copy()
    raised[..., 1] += 0.02  # the whole body 2 cm up: each planted joint stands 1 cm past the margin
    hard = footfix.fix_foot_contacts(raised, contacts, FPS, reference=clean, soft_reach_m=0.0)
    soft = footfix.fix_foot_contacts(raised, contacts, FPS, reference=clean)
    np.testing.assert_allclose(hard[:, [3, 4, 7, 8], 1] - clean[:, [3, 4, 7, 8], 1], footfix.LIFT_MARGIN_M, atol=1e-6)
    assert np.linalg.norm(hard[:, [2, 6]] - raised[:, [2, 6]], axis=-1).min() > 0.04  # the knee pops: 4.1 cm
    np.testing.assert_allclose(_knee_angles(hard), 172.3, atol=0.05)  # from 160 degrees
    assert np.linalg.norm(soft[:, [2, 6]] - raised[:, [2, 6]], axis=-1).max() < 2e-4
    np.testing.assert_allclose(_knee_angles(soft), 160.0, atol=1e-6)
    np.testing.assert_allclose(soft[:, [3, 7], 1] - clean[:, [3, 7], 1], 0.02, atol=1e-5)  # the ankles as G had them
    np.testing.assert_allclose(soft[:, [4, 8], 1] - clean[:, [4, 8], 1], footfix.LIFT_MARGIN_M, atol=2e-4)
    assert metrics.contacts_kept(clean, soft, FPS) == 1.0
    for fixed in (hard, soft):
        np.testing.assert_allclose(features.bone_lengths(fixed), features.bone_lengths(raised), atol=1e-9)


@pytest.mark.shared
def test_fix_feet_on_real_walk_and_through_stylize(shared_mocap: Path) -> None:
    target, _ = stylize.read_input(shared_mocap / CMU_WALK, FPS)
    clean = target.positions
    sliding = _slide(clean)
    contacts = features.foot_contacts(clean, FPS)
    fixed = footfix.fix_foot_contacts(sliding, contacts, FPS)
    before, after = features.skating(sliding, FPS)[0], features.skating(fixed, FPS)[0]
    assert after < 0.6 * before
    np.testing.assert_allclose(features.bone_lengths(fixed), features.bone_lengths(sliding), atol=1e-9)
    # With the input as reference the pins follow the input foot: the slide goes, a clean clip stays as it is
    # (a frozen pin would move it by centimetres: planted joints travel 2-9 cm within detected contacts).
    following = footfix.fix_foot_contacts(sliding, contacts, FPS, reference=clean)
    assert features.skating(following, FPS)[0] < 0.6 * before
    assert np.abs(footfix.fix_foot_contacts(clean, contacts, FPS, reference=clean) - clean).max() < 2e-3
    assert np.abs(footfix.fix_foot_contacts(clean, contacts, FPS) - clean).max() > 0.02

    class SlidingModel:
        """A stand-in 'network' whose output is the input slid back and forth: stylize_clip's fix_feet path."""

        styles, fps, paces, reference = ["slide"], FPS, {}, None

        def stylize_many(self, clips: list[np.ndarray], styles: list[str], strength: float) -> list[np.ndarray]:
            return [features.encode(_slide(features.decode(f, FPS)), FPS) for f in clips]

    clip = stylize.stylize_clip(SlidingModel(), clean, FPS, "slide", options=StylizeOptions(fix_feet=True))
    assert features.skating(clip.final, FPS)[0] < 0.6 * features.skating(clip.projected, FPS)[0]
    assert stylize.bone_length_error(clip.final) < 1e-9
    np.testing.assert_allclose(motion_positions(clip.motion(FPS)), clip.final, atol=1e-9)
    with pytest.raises(ValueError, match="runs at 60 fps"):
        stylize.stylize_clip(SlidingModel(), clean, 30.0, "slide")


@pytest.mark.shared
def test_fix_feet_puts_a_lifted_leg_down_on_a_real_walk(shared_mocap: Path) -> None:
    """A stand-in network that lifts the right leg 6 cm through the whole real CMU walk (what G did to a CMU
    performer): before the fix the right foot keeps under half of the input's planted frames, after it (through
    stylize_clip, the CLI's and the evaluation's path) nearly all of them, with exact bones and the touch-down
    order of the input."""
    from reslgan.inference import pace

    target, _ = stylize.read_input(shared_mocap / CMU_WALK, FPS)
    clean = target.positions

    class LiftingModel:
        styles, fps, paces, reference = ["lift"], FPS, {}, None

        def stylize_many(self, clips: list[np.ndarray], styles: list[str], strength: float) -> list[np.ndarray]:
            out = []
            for f in clips:
                p = features.decode(f, FPS)
                knee, ankle = footfix.two_bone_ik(p[:, 5], p[:, 6], p[:, 7], p[:, 7] + [0.0, 0.06, 0.0])
                p[:, 8] += ankle - p[:, 7]
                p[:, 6], p[:, 7] = knee, ankle
                out.append(features.encode(p, FPS))
            return out

    lifted = stylize.stylize_clip(LiftingModel(), clean, FPS, "lift", options=StylizeOptions(fix_feet=False))
    fixed = stylize.stylize_clip(LiftingModel(), clean, FPS, "lift", options=StylizeOptions(fix_feet=True))
    assert metrics.contacts_kept(clean, lifted.final, FPS) < 0.6  # the left foot alone: 0.50
    assert metrics.contacts_kept(clean, fixed.final, FPS) > 0.99  # 1.00
    assert stylize.bone_length_error(fixed.final) < 1e-9
    contacts = features.foot_contacts(clean, FPS)
    assert pace.order_kept(contacts, features.foot_contacts(fixed.final, FPS), 1.0, FPS)
    assert not pace.order_kept(contacts, features.foot_contacts(lifted.final, FPS), 1.0, FPS)


class _SameModel:
    """A stand-in network whose output is its input, with a neutral reference: what is left is the posture step."""

    styles, fps, paces = ["same"], FPS, {}

    def __init__(self, features_: np.ndarray, offset: np.ndarray) -> None:
        """The reference is the clip's own 120-frame windows (half overlapping) with ``offset`` (63,) taken off
        their pose, each 16 times: the clip then stands exactly ``offset`` away from it (each window's 16 nearest
        reference windows are its own copies)."""
        from reslgan.data.windows import window_starts
        from reslgan.inference.posture import REFERENCE_K, NeutralReference

        wins = np.stack([features_[a : a + 120] for a in window_starts(len(features_), 120, 60)])
        wins = np.repeat(wins, REFERENCE_K, axis=0)
        wins[..., : features.N_POSE] -= offset
        self.reference = NeutralReference.of_windows(wins)

    def stylize_many(self, clips: list[np.ndarray], styles: list[str], strength: float) -> list[np.ndarray]:
        return [np.array(f) for f in clips]


@pytest.mark.shared
def test_posture_drop_takes_the_performers_own_posture_off_before_the_network(shared_mocap: Path) -> None:
    """--posture drop (the default) moves the input's mean pose to the neutral reference's at its speed before G,
    as part of the change the strength scales; keep leaves it. A stand-in network that returns its input shows
    exactly what the step does on a real CMU walk whose 'neutral reference' is the walk itself 3 cm further back."""
    from reslgan.inference.posture import offset_size

    positions = stylize.read_input(shared_mocap / CMU_WALK, FPS)[0].positions
    feats = features.encode(positions, FPS)
    lean = np.zeros((21, 3))
    lean[9:, 2] = 0.03  # the trunk, head and arms 3 cm forward (local z) of the reference's
    lean = lean.ravel()
    same = _SameModel(feats, lean)

    def pose_change(strength: float, posture: str) -> np.ndarray:
        options = StylizeOptions(fix_feet=False, strength=strength, posture=posture)
        clip = stylize.stylize_clip(same, positions, FPS, "same", options)
        if posture == "drop":  # as much of it as was dropped
            np.testing.assert_allclose(clip.dropped_posture, strength * lean, atol=1e-9)
            assert offset_size(clip.dropped_posture) == pytest.approx(strength * 0.03 * 12 / 21)
        else:
            assert clip.dropped_posture is None
        return features.encode(clip.raw, FPS)[:, : features.N_POSE] - feats[:, : features.N_POSE]

    np.testing.assert_allclose(pose_change(1.0, "drop"), np.broadcast_to(-lean, feats[:, :63].shape), atol=1e-6)
    np.testing.assert_allclose(pose_change(0.5, "drop"), np.broadcast_to(-lean / 2, feats[:, :63].shape), atol=1e-6)
    assert np.abs(pose_change(0.0, "drop")).max() < 1e-6  # strength 0 is still the input
    assert np.abs(pose_change(1.0, "keep")).max() < 1e-6
    # The posture is the performer's at their own pace: a slowed-down clip drops the same offset.
    slowed = stylize.stylize_clip(same, positions, FPS, "same", options=StylizeOptions(fix_feet=False, pace=0.7))
    assert len(slowed.input) > len(positions)
    np.testing.assert_allclose(slowed.dropped_posture, lean, atol=1e-9)
    with pytest.raises(ValueError, match="unknown posture mode 'stand'"):
        stylize.stylize_clip(same, positions, FPS, "same", options=StylizeOptions(posture="stand"))


@pytest.mark.shared
def test_pace_plays_the_networks_output_at_the_styles_pace(shared_mocap: Path) -> None:
    """--pace runs G on the input at the performer's own pace and plays its output (and the input) at the style's
    pace after it: G never sees a uniformly slowed walk (long strides at a slow cadence), which it was not trained
    on. The root is the input's, so the output's floor path is the input's curve."""
    from reslgan.inference import pace

    positions = stylize.read_input(shared_mocap / CMU_WALK, FPS)[0].positions
    seen: list[int] = []

    class Lean:
        """A stand-in network that leans the trunk 4 cm forward and records the frames it was given."""

        styles, fps, paces, reference = ["lean"], FPS, {"lean": 0.7}, None

        def stylize_many(self, clips: list[np.ndarray], styles: list[str], strength: float) -> list[np.ndarray]:
            seen.extend(len(f) for f in clips)
            out = [np.array(f) for f in clips]
            for f in out:
                f[:, 3 * 9 + 2 : 63 : 3] += 0.04 * strength
            return out

    own = stylize.stylize_clip(Lean(), positions, FPS, "lean", options=StylizeOptions(fix_feet=False))
    slow = stylize.stylize_clip(Lean(), positions, FPS, "lean", options=StylizeOptions(fix_feet=False, pace="style"))
    assert seen == [len(positions), len(positions)]
    np.testing.assert_allclose(slow.input, pace.warp(positions, 0.7), atol=1e-12)
    np.testing.assert_allclose(slow.raw, pace.warp(own.raw, 0.7), atol=1e-9)
    assert pace.arc_length_path_error(positions, slow.final) < 1e-4  # the resampled curve, to 0.1 mm


@pytest.mark.shared
def test_the_foot_fix_keeps_the_feet_where_the_dropped_posture_put_them(shared_mocap: Path) -> None:
    """A performer who stands 3 cm lower over the same toes than the neutral reference (the CMU walks: their
    ankles sit 2-5 cm lower) is raised 3 cm by the posture drop. The foot fix must then plant the feet at the
    input's height plus that, not pull them back down under the raised hips: that straightened the legs."""
    positions = stylize.read_input(shared_mocap / CMU_WALK, FPS)[0].positions
    lower = np.zeros((21, 3))
    lower[:, 1] = -0.03
    lower[list(features.TOES), 1] = 0.0  # the same toes: the floor is the same
    same = _SameModel(features.encode(positions, FPS), lower.ravel())

    contacts = features.foot_contacts(positions, FPS)
    for posture, raised in (("drop", 0.03), ("keep", 0.0)):
        clip = stylize.stylize_clip(same, positions, FPS, "same", options=StylizeOptions(posture=posture))
        for column, joint in ((0, 3), (2, 7)):  # the planted ankles
            planted = contacts[:, column] > 0.5
            lift = float(np.mean(clip.final[planted, joint, 1] - positions[planted, joint, 1]))
            assert lift == pytest.approx(raised, abs=0.005), (posture, joint)
        # The fix moved the feet along with the legs, so it bent or straightened the knees by little.
        bend = np.abs(_knee_angles(clip.final) - _knee_angles(clip.projected)).mean()
        assert bend < 1.5, (posture, bend)


# ------------------------------------------------------------------------------------ one path, batches


@pytest.mark.shared
def test_cli_output_is_what_evaluation_measures(tiny_model: Path, shared_mocap: Path, tmp_path: Path) -> None:
    """The evaluation stylises the data stage's clip with stylize_clip; the CLI's BVH holds the same motion."""
    from reslgan.cli import main
    from reslgan.data import dataset

    src = shared_mocap / CMU_WALK
    out = tmp_path / "cli.bvh"
    own = tmp_path / "own.bvh"
    assert main(["stylize", str(src), "--model", str(tiny_model), "--style", "tired", "-o", str(out), "--rig",
                 "canonical"]) == 0  # fmt: skip
    assert main(["stylize", str(src), "--model", str(tiny_model), "--style", "tired", "-o", str(own)]) == 0
    clip = dataset.prepare_clip({"clip": "c", "path": str(src), "action": "walk", "style": "neutral"}, FPS)
    evaluated = stylize.stylize_clip(stylize.load_model(tiny_model), clip.positions, FPS, "tired").final
    from_file = motion_positions(bvh.read(out))
    # the clip store keeps float32 positions and the BVH 6 decimals of degrees: equal to a tenth of a millimetre
    assert from_file.shape == evaluated.shape and np.abs(from_file - evaluated).max() < 1e-4
    # on the input's own rig (120 fps, CMU MB-2010), read back onto the canonical skeleton: the same motion
    from reslgan.mocap.retarget import load_canonical

    assert np.abs(load_canonical(own, "auto", FPS).positions - evaluated).max() < 1e-4


@pytest.mark.shared
def test_batch_stylize_cli_skips_bad_inputs(tiny_model: Path, shared_mocap: Path, tmp_path: Path) -> None:

    inputs = tmp_path / "in"
    (inputs / "sub").mkdir(parents=True)
    (inputs / "sub" / "walk.bvh").write_bytes((shared_mocap / CMU_WALK).read_bytes())
    (inputs / "broken.bvh").write_text("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n")
    bandai = shared_mocap / BANDAI_WALK
    out = tmp_path / "out"
    args = ["stylize", str(inputs), str(bandai), str(tmp_path / "nope.bvh"), "--model", str(tiny_model),
            "--style", "tired", "--style", "old", "-o", str(out)]  # fmt: skip
    proc = subprocess.run([sys.executable, "-m", "reslgan", *args], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr  # two inputs failed: reported, skipped, exit 2 at the end
    errors = [line for line in proc.stderr.splitlines() if line.startswith("error: ")]
    assert len(errors) == 2 and any(f"{inputs / 'broken.bvh'}:" in e for e in errors)
    assert any("nope.bvh: No such file" in e for e in errors)
    written = sorted(str(p.relative_to(out)) for p in out.rglob("*.bvh"))
    assert written == ["old/dataset-1_walk_normal_001.bvh", "old/walk.bvh", "tired/dataset-1_walk_normal_001.bvh",
                       "tired/walk.bvh"]  # fmt: skip
    assert not [p for p in out.rglob("*") if p.name.startswith(".")]  # nothing half-written
    assert "4 file(s) written (2 style(s)), 2 input(s) failed" in proc.stdout
    # each output is the single-file result for that input and style (batched networks: float sums of another
    # batch size, so to 1e-5 m rather than bit for bit)
    one = stylize.stylize_file(tiny_model, "old", bandai, tmp_path / "one.bvh")
    assert one.frames == bvh.read(out / "old" / "dataset-1_walk_normal_001.bvh").n_frames
    np.testing.assert_allclose(motion_positions(bvh.read(out / "old" / "dataset-1_walk_normal_001.bvh")),
                               motion_positions(bvh.read(tmp_path / "one.bvh")), atol=1e-5)  # fmt: skip


def test_batch_names_must_not_collide(tmp_path: Path) -> None:
    for d in ("a", "b"):
        (tmp_path / d).mkdir()
        (tmp_path / d / "walk.bvh").write_text("x")
    files, bad = batch.collect_inputs([tmp_path / "a", tmp_path / "b", tmp_path / "none"])
    assert [p.name for p in files] == ["walk.bvh", "walk.bvh"] and bad[0][1].endswith("No such file or directory")
    with pytest.raises(ValueError, match=r"two inputs would write the same output name walk\.bvh"):
        batch.output_paths(files, ["old"], tmp_path / "out")


@pytest.mark.shared
def test_stylize_library_writes_index_and_rejects(tiny_model: Path, shared_mocap: Path, tmp_path: Path) -> None:
    (tmp_path / "bad.bvh").write_text("not a bvh")
    result = batch.stylize_library(tiny_model, [shared_mocap / CMU_WALK, tmp_path / "bad.bvh"], tmp_path / "lib",
                                     progress=False)  # fmt: skip
    assert len(result.reports) == 2 and len(result.failed) == 1  # every style of the model: old, tired
    index = (tmp_path / "lib" / "index.tsv").read_text().splitlines()
    assert index[0].split("\t")[:3] == ["input", "style", "output"] and len(index) == 3
    rejects = (tmp_path / "lib" / "rejects.tsv").read_text().splitlines()
    assert len(rejects) == 2 and "bad.bvh" in rejects[1] and "\tstylize\t" in rejects[1]
    with pytest.raises(ValueError, match=r"on_bad_input: fail.*bad\.bvh"):
        batch.stylize_library(tiny_model, [tmp_path / "bad.bvh"], tmp_path / "lib2", on_bad_input="fail",
                                progress=False)  # fmt: skip


# ------------------------------------------------------------------------------------------- streaming


@pytest.mark.shared
def test_streaming_matches_offline(shared_mocap: Path, tmp_path: Path) -> None:
    """A stream of frames gives the offline stylisation (same R window) frame by frame, latency frames late."""
    from reslgan.inference.streaming import Streamer
    from reslgan.train.models import Generator, GeneratorConfig, RefineConfig, RefineNet, save_trained

    positions = stylize.read_input(shared_mocap / CMU_WALK, FPS)[0].positions
    feats = features.encode(positions, FPS)
    torch.manual_seed(0)
    gen = Generator(2, GeneratorConfig(enc_hidden=32, hidden=24, keep_root=True, output_init_scale=3.0))
    ref = RefineNet(RefineConfig(channels=(16, 16), upsample="linear"))
    meta = {"styles": ["old", "tired"], "neutral": "neutral", "mean": feats.mean(0).tolist(),
            "std": np.maximum(feats.std(0), 1e-3).tolist(), "generator_config": gen.config.to_dict(),
            "refine_config": ref.config.to_dict(), "variant": "full", "fps": FPS, "refine_window": 16,
            "refine_hop": 8, "refine_mode": "delta", "smooth_sigma_frames": 3.0}  # fmt: skip
    save_trained(tmp_path / "m.npz", gen.eval(), ref.eval(), meta)
    model = stylize.load_model(tmp_path / "m.npz")
    offline = stylize.stylize_clip(model, positions, FPS, "tired", StylizeOptions(fix_feet=False, posture="keep"))
    stream = Streamer(model, "tired", refine_window=16, refine_hop=8)
    assert stream.latency == 16 + 16 + 9  # facing window, refine window, low-pass radius (frames)
    out, delays = [], []
    for k, frame in enumerate(positions):
        got = stream.push(frame)
        delays += [k - f.index for f in got]
        out += got
    # a frame comes out at most `latency` frames after it went in (R runs every hop frames: some wait less)
    assert max(delays) == stream.latency and min(delays) == stream.latency - 8 + 1
    out += stream.flush()
    assert [f.index for f in out] == list(range(len(positions)))
    streamed = np.stack([f.positions for f in out])
    assert np.abs(streamed - offline.final).max() < 1e-4  # metres, every frame (this clip ends on a hop)
    assert np.abs(np.stack([f.quats for f in out]) - offline.quats).max() < 1e-4
    assert np.abs(streamed - positions).max() > 1e-3  # and it did stylise
    with pytest.raises(ValueError, match="has ended"):
        stream.push(positions[0])
    # A long stream (the clip four times over) keeps a bounded window of frames and still equals offline.
    looped = np.concatenate([positions + [2.0 * k, 0.0, 0.0] for k in range(4)])
    offline = stylize.stylize_clip(model, looped, FPS, "tired", options=StylizeOptions(fix_feet=False, posture="keep"))
    stream = Streamer(model, "tired", refine_window=16, refine_hop=8)
    out = [f for frame in looped for f in stream.push(frame)] + stream.flush()
    assert stream.frames_held <= 256 < len(looped)
    gap = np.stack([f.positions for f in out]) - offline.final  # to the end: the clip does not end on a hop, and
    assert np.abs(gap).max() < 1e-4  # the stream's flush runs offline's last window (windows.window_starts)
    # A stream shorter than one R window: R on the whole clip, as offline.
    short = positions[:40]
    model.refine_window = 64  # offline's window for this check: longer than the clip
    offline = stylize.stylize_clip(model, short, FPS, "tired", options=StylizeOptions(fix_feet=False, posture="keep"))
    stream = Streamer(model, "tired", refine_window=64, refine_hop=32)
    out = [f for frame in short for f in stream.push(frame)] + stream.flush()
    assert np.abs(np.stack([f.positions for f in out]) - offline.final).max() < 1e-4


def _bandai2(kind: str, number: int) -> str:
    return f"styled/bandai2/dataset-2_{kind}_normal_{number:03d}.bvh"


@pytest.mark.shared
def test_posture_drop_keeps_a_real_turns_lean_into_its_curve(shared_mocap: Path) -> None:
    """Real walkers lean into a curve (Bandai-2 neutral turns: 2-3 degrees on the turning frames). ``--posture drop``
    compares a turn with neutral motion turning the same way at the same rate, so that lean is not taken for the
    performer's own posture: through a stand-in network that returns its input, a real left and a real right turn
    (not among the reference's clips) keep their lean into the curve within 1 degree and their heading within 2."""
    from reslgan.data.windows import window_starts
    from reslgan.evaluate import turns
    from reslgan.inference.posture import NeutralReference

    def load(relpath: str) -> np.ndarray:
        return stylize.read_input(shared_mocap / relpath, FPS)[0].positions

    wins = []
    for kind in ("walk", "walk-turn-left", "walk-turn-right"):
        for number in (1, 2, 4, 7):
            f = features.encode(load(_bandai2(kind, number)), FPS)
            wins += [f[a : a + 120] for a in window_starts(len(f), 120, 60)]
    model = _SameModel(np.zeros((120, 66)), np.zeros(63))
    model.reference = NeutralReference.of_windows(np.stack(wins))
    for kind in ("walk-turn-left", "walk-turn-right"):
        positions = load(_bandai2(kind, 8))
        clip = stylize.stylize_clip(model, positions, FPS, "same")
        assert clip.dropped_posture is not None
        got = turns.turn_figures(positions, clip.final, FPS)
        assert got["lean_in_deg"] > 1.5, kind
        assert abs(got["lean_out_deg"] - got["lean_in_deg"]) <= 1.0, (kind, got)
        assert got["heading_err_deg"] <= 2.0, (kind, got)


@pytest.mark.shared
@pytest.mark.parametrize("style", ["old", "tired"])
def test_a_real_turn_stylized_still_leans_into_its_curve_and_faces_along_it(turn_model: Path, shared_mocap: Path,
                                                                            style: str) -> None:  # fmt: skip
    """Real neutral turns the model never saw, one each way, made old and tired by a small model trained on real
    turns: the trunk still leans into the curve (the inputs lean 2.4-2.8 degrees into it on their turning frames;
    the outputs at least 0.5 degree, where matching a turn with turns both ways left a right turn at -0.2 to 0.3)
    and the pelvis and chest face where the input's do (within 8 degrees). The evaluation holds the default model to
    the stricter goals (0.6 of the input's lean, within 1 degree) over many clips."""
    from reslgan.evaluate import turns
    from reslgan.inference.engine import load_trained

    model = load_trained(turn_model)
    for kind in ("walk-turn-left", "walk-turn-right"):
        positions = stylize.read_input(shared_mocap / _bandai2(kind, 8), FPS)[0].positions
        got = turns.turn_figures(positions, stylize.stylize_clip(model, positions, FPS, style).final, FPS)
        assert got["lean_in_deg"] > 2.0
        assert got["lean_out_deg"] >= 0.5, (kind, got)
        assert got["heading_err_deg"] <= 8.0, (kind, got)
