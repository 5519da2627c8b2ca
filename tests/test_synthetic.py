"""Synthetic CMU-skeleton clips: determinism, the release's layout and T-pose frame, styles that differ
measurably under forward kinematics, plausible feet, and write_dataset's files."""

from __future__ import annotations

import csv
import time
from pathlib import Path

import numpy as np
import pytest
from scipy.ndimage import uniform_filter1d

from reslgan.data import synthetic
from reslgan.mocap import bvh
from reslgan.mocap.kinematics import motion_positions
from reslgan.mocap.skeleton import CMU_UNIT_M

J = {name: k for k, name in enumerate(synthetic.CMU31_NAMES)}
FEET = [J["LeftFoot"], J["LeftToeBase"], J["RightFoot"], J["RightToeBase"]]
HANDS = [J["LeftHand"], J["RightHand"]]


def positions_m(motion) -> np.ndarray:
    """FK positions in metres without the T-pose frame 0."""
    return motion_positions(motion)[1:] * CMU_UNIT_M


def gait_stats(motion) -> dict[str, float]:
    """Style measures of one clip (metres, degrees, Hz), all relative to the walking direction."""
    p = positions_m(motion)
    fps = motion.fps
    hips = p[:, 0]
    window = int(round(fps / motion.meta["cadence_hz"]))  # one gait cycle
    path = uniform_filter1d(hips[:, [0, 2]], window, axis=0)
    vel = np.gradient(path, axis=0) * fps
    core = slice(window, len(p) - window)
    heading = vel / np.linalg.norm(vel, axis=1, keepdims=True)
    spine = p[:, J["Neck1"]] - hips
    hand_rel = p[:, HANDS][:, :, [0, 2]] - hips[:, None, [0, 2]]
    hand_fwd = np.einsum("thk,tk->th", hand_rel, heading)
    lateral = np.einsum("tk,tk->t", hips[:, [0, 2]] - path, np.stack([heading[:, 1], -heading[:, 0]], axis=1))
    thigh = p[:, J["LeftLeg"]] - p[:, J["LeftUpLeg"]]
    shank = p[:, J["LeftFoot"]] - p[:, J["LeftLeg"]]
    cos_knee = np.sum(thigh * shank, 1) / np.linalg.norm(thigh, axis=1) / np.linalg.norm(shank, axis=1)
    knee = np.degrees(np.arccos(np.clip(cos_knee, -1.0, 1.0)))
    ankle_y = p[:, J["LeftFoot"], 1] - p[:, J["LeftFoot"], 1].mean()
    spectrum = np.abs(np.fft.rfft(ankle_y, n=16 * len(ankle_y)))  # zero-padded: a finer peak
    freqs = np.fft.rfftfreq(16 * len(ankle_y), 1 / fps)
    neck = p[:, J["Head"]] - p[:, J["Neck1"]]
    return {
        "speed": float(np.linalg.norm(vel[core], axis=1).mean()),
        "cadence_hz": float(freqs[1 + np.argmax(spectrum[1:])]),
        "lean": float(np.degrees(np.arccos(spine[:, 1] / np.linalg.norm(spine, axis=1))).mean()),
        "head_pitch": float(np.degrees(np.arccos(neck[:, 1] / np.linalg.norm(neck, axis=1))).mean()),
        "hand_height": float((p[:, HANDS, 1] - hips[:, None, 1]).mean()),
        "hand_forward": float(hand_fwd[core].mean()),
        "arm_swing": float(np.ptp(hand_fwd[core], axis=0).mean()),
        "sway": float(np.std(lateral[core]) * np.sqrt(2)),
        "knee_max": float(knee.max()),
    }


def mean_stats(style: str, action: str, seeds=range(3), seconds: float = 4.0) -> dict[str, float]:
    rows = [gait_stats(synthetic.generate_clip(style, action, s, seconds)) for s in seeds]
    return {k: float(np.mean([r[k] for r in rows])) for k in rows[0]}


@pytest.fixture(scope="module")
def walk_stats() -> dict[str, dict[str, float]]:
    return {style: mean_stats(style, "walk") for style in ("neutral", "tired", "zombie")}


def test_skeleton_and_layout_match_the_cmu_release(shared_mocap: Path) -> None:
    real = bvh.read(shared_mocap / "cmu" / "mb2010" / "12_01.bvh")
    skel = synthetic.CMU31
    assert skel.names == real.skeleton.names
    np.testing.assert_array_equal(skel.parents, real.skeleton.parents)
    np.testing.assert_allclose(skel.offsets, real.skeleton.offsets, atol=1e-9)
    assert sorted(skel.end_sites) == sorted(real.skeleton.end_sites)
    for k, site in real.skeleton.end_sites.items():
        np.testing.assert_allclose(skel.end_sites[k], site, atol=1e-9)
    assert synthetic.CMU31_CHANNELS == real.channels
    assert synthetic.CMU31_ROTATION_ORDERS == real.rotation_orders
    np.testing.assert_array_equal(real.euler[0], synthetic.tpose_euler())  # the release's frame 0
    assert real.fps == pytest.approx(synthetic.CAPTURE_FPS, rel=1e-4)


def test_clip_shape_tpose_frame_and_determinism() -> None:
    a = synthetic.generate_clip("zombie", "walk", seed=7, seconds=1.5)
    b = synthetic.generate_clip("zombie", "walk", seed=7, seconds=1.5)
    c = synthetic.generate_clip("zombie", "walk", seed=8, seconds=1.5)
    assert a.n_frames == 1 + 180 and a.euler.shape == (181, 31, 3) and a.translations.shape == (181, 31, 3)
    assert a.fps == 120.0 and a.skeleton is synthetic.CMU31 and a.channels == synthetic.CMU31_CHANNELS
    np.testing.assert_array_equal(a.euler, b.euler)
    np.testing.assert_array_equal(a.translations, b.translations)
    assert np.abs(a.euler[1:] - c.euler[1:]).max() > 1.0
    # Frame 0: zeros except LeftUpLeg Z -21, RightUpLeg Z 21, Neck X -16, Neck1 X 21, Head X 11, arms Z -+8.
    tpose = a.euler[0]
    assert tpose[J["LeftUpLeg"]].tolist() == [-21.0, 0.0, 0.0] and tpose[J["RightUpLeg"]].tolist() == [21.0, 0, 0]
    assert tpose[J["Neck"]].tolist() == [0, 0, -16.0] and tpose[J["Head"]].tolist() == [0, 0, 11.0]
    assert np.count_nonzero(tpose) == 7
    np.testing.assert_array_equal(a.translations[0, 0], a.translations[1, 0])  # root stays where frame 1 is
    np.testing.assert_array_equal(a.translations[:, 1:], np.broadcast_to(synthetic.CMU31.offsets[1:], (181, 30, 3)))
    other_fps = synthetic.generate_clip("neutral", "run", seed=1, seconds=2.0, fps=30.0)
    assert other_fps.n_frames == 61 and other_fps.fps == 30.0


def test_clip_values_are_pinned() -> None:
    # Frame 30 of one clip, as written before the rotation code moved to reslgan.mocap.rotations (its quaternion
    # arithmetic and scipy's Euler extraction agree to ~1e-12 degrees): refactors must not move the data.
    clip = synthetic.generate_clip("zombie", "walk", seed=3, seconds=0.5, subject="syn01")
    expected = {
        "Hips": [-16.906152269, -71.131895093, 19.059049184],
        "LeftUpLeg": [-15.810883614, 2.209566304, 3.766831436],
        "LeftFoot": [0.519452056, 2.099996177, -4.972377238],
        "Spine1": [3.337480255, -1.253374718, 1.006721423],
        "RightArm": [-17.119537849, 80.981044499, -107.321095557],
    }
    for name, zyx in expected.items():
        np.testing.assert_allclose(clip.euler[30, J[name]], zyx, atol=1e-8, err_msg=name)
    np.testing.assert_allclose(clip.translations[30, 0], [-19.471646655, 16.574749059, 18.081426846], atol=1e-8)


def test_same_seed_gives_the_same_start_and_turning_for_every_style() -> None:
    a = positions_m(synthetic.generate_clip("neutral", "walk", seed=3, seconds=2.0))[:, 0, [0, 2]]
    b = positions_m(synthetic.generate_clip("tired", "walk", seed=3, seconds=2.0))[:, 0, [0, 2]]
    assert np.linalg.norm(a[0] - b[0]) < 0.1  # same start up to the styles' different sway
    da, db = a[-1] - a[0], b[-1] - b[0]
    assert np.dot(da, db) / np.linalg.norm(da) / np.linalg.norm(db) > np.cos(np.radians(10))
    assert np.linalg.norm(db) < 0.8 * np.linalg.norm(da)  # tired walks slower along it


def test_pipeline_drops_the_tpose_frame_and_retargets() -> None:
    from reslgan.mocap import retarget

    clip = synthetic.generate_clip("neutral", "walk", seed=2, seconds=2.0)
    dropped = retarget.drop_tpose_frame(clip)
    assert dropped.n_frames == clip.n_frames - 1
    np.testing.assert_array_equal(dropped.euler, clip.euler[1:])
    out = retarget.retarget(dropped)
    assert out.family == synthetic.SKELETON_FAMILY and out.positions.shape == (120, 21, 3)


def test_unknown_style_or_action_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="unknown synthetic style 'happy'.*zombie"):
        synthetic.generate_clip("happy", "walk", 0, 1.0)
    with pytest.raises(ValueError, match="unknown synthetic action 'jump'.*run"):
        synthetic.generate_clip("neutral", "jump", 0, 1.0)


def test_styles_differ_measurably(walk_stats: dict[str, dict[str, float]]) -> None:
    neutral, tired, zombie = walk_stats["neutral"], walk_stats["tired"], walk_stats["zombie"]
    # Zombie: arms raised forward, hands near shoulder height and well in front of the body.
    assert zombie["hand_height"] > neutral["hand_height"] + 0.35
    assert zombie["hand_forward"] > neutral["hand_forward"] + 0.3
    assert zombie["sway"] > 1.6 * neutral["sway"]
    assert zombie["knee_max"] < neutral["knee_max"] - 15
    # Tired: forward lean, arms hanging with little swing, slower.
    assert tired["lean"] > neutral["lean"] + 10 and 17 < tired["lean"] < 30
    assert neutral["lean"] < 8
    assert tired["head_pitch"] > neutral["head_pitch"] + 20  # head down
    assert tired["arm_swing"] < 0.5 * neutral["arm_swing"]
    assert tired["hand_height"] < neutral["hand_height"]
    assert tired["speed"] < neutral["speed"] and tired["cadence_hz"] < neutral["cadence_hz"]
    assert zombie["speed"] < tired["speed"] and zombie["cadence_hz"] < neutral["cadence_hz"]


def test_speed_and_cadence(walk_stats: dict[str, dict[str, float]]) -> None:
    walk = walk_stats["neutral"]
    run = mean_stats("neutral", "run")
    assert 0.8 < walk["speed"] < 1.6 and 2.3 < run["speed"] < 3.8
    assert 0.8 < walk["cadence_hz"] < 1.1 and run["cadence_hz"] > 1.25 * walk["cadence_hz"]
    for seed in range(3):
        clip = synthetic.generate_clip("tired", "run", seed, 4.0)
        assert gait_stats(clip)["speed"] == pytest.approx(clip.meta["speed_mps"], rel=0.05)
    speeds = [synthetic.generate_clip("neutral", "walk", s, 0.1).meta["speed_mps"] for s in range(20)]
    assert 1.3 * 0.85 <= min(speeds) < max(speeds) <= 1.3 * 1.15 and np.std(speeds) > 0.05


@pytest.mark.parametrize("style", ["neutral", "tired", "zombie", "old"])
@pytest.mark.parametrize("action", ["walk", "run"])
def test_feet_on_the_floor_and_planted(style: str, action: str) -> None:
    p = positions_m(synthetic.generate_clip(style, action, seed=11, seconds=3.0))
    feet = p[:, FEET, 1]
    assert 0.0 < feet.min() < 0.04  # the toe joint touches down ~2.5 cm up
    assert p[..., 1].min() > -0.01  # nothing goes through the floor
    toes, ankles = p[:, [J["LeftToeBase"], J["RightToeBase"]]], p[:, [J["LeftFoot"], J["RightFoot"]]]
    toe_up, ankle_up = toes[..., 1] - toes[..., 1].min(), ankles[..., 1] - ankles[..., 1].min()
    toe_speed = np.linalg.norm(np.gradient(toes[..., [0, 2]], axis=0), axis=-1) * 120.0
    ankle_speed = np.linalg.norm(np.gradient(ankles[..., [0, 2]], axis=0), axis=-1) * 120.0
    flat = (toe_up < 0.005) & (ankle_up < 0.005)  # foot flat on the floor
    assert flat.mean() > 0.1
    assert np.percentile(np.maximum(toe_speed, ankle_speed)[flat], 95) < 0.12  # planted feet do not slide
    assert np.percentile(toe_speed[toe_up < 0.005], 90) < 0.08  # nor does the toe while the heel rolls up
    both_up = (np.minimum(ankle_up, toe_up) > 0.015).all(axis=1)  # neither heel nor toe on the floor
    if action == "walk":
        assert both_up.mean() < 0.02  # always a foot on the ground
    else:
        assert both_up.mean() > 0.1  # flight phase


def test_write_dataset_files_labels_and_determinism(tmp_path: Path) -> None:
    spec = {"clips_per_style": 2, "styles": ["neutral", "zombie"], "actions": ["walk", "run"], "seconds": 1.0,
            "subjects": 2}  # fmt: skip
    rows = synthetic.write_dataset(tmp_path / "a", spec, seed=5)
    assert len(rows) == 8
    with open(tmp_path / "a" / "labels.tsv", newline="") as fh:
        table = list(csv.DictReader(fh, delimiter="\t"))
    assert list(table[0]) == ["path", "action", "style", "subject", "skeleton", "fps"]
    assert [{**r, "fps": float(r["fps"])} for r in table] == rows
    assert {r["subject"] for r in rows} == {"syn01", "syn02"} and {r["skeleton"] for r in rows} == {"cmu_mb2010_31j"}
    assert table[0]["fps"] == "120"
    files = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert files == sorted([r["path"] for r in rows] + ["labels.tsv"])  # no temp files left
    for row in rows:
        motion = bvh.read(tmp_path / "a" / row["path"])
        assert motion.skeleton.names == synthetic.CMU31_NAMES and motion.n_frames == 121
        assert motion.fps == pytest.approx(120.0, rel=1e-6)
        np.testing.assert_array_equal(motion.euler[0], synthetic.tpose_euler())
        p = positions_m(motion)
        hands_up = (p[:, HANDS, 1] - p[:, :1, 1]).mean() > 0.1
        assert hands_up == (row["style"] == "zombie")
    synthetic.write_dataset(tmp_path / "b", spec, seed=5)
    synthetic.write_dataset(tmp_path / "c", spec, seed=6)
    for row in rows + [{"path": "labels.tsv"}]:
        assert (tmp_path / "a" / row["path"]).read_bytes() == (tmp_path / "b" / row["path"]).read_bytes()
    assert (tmp_path / "a" / rows[0]["path"]).read_bytes() != (tmp_path / "c" / rows[0]["path"]).read_bytes()


def test_write_dataset_rejects_a_bad_spec_before_writing(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="unknown synthetic style 'angry'"):
        synthetic.write_dataset(tmp_path / "x", {"styles": ["neutral", "angry"]}, seed=0)
    with pytest.raises(ValueError, match="clips_per_style"):
        synthetic.write_dataset(tmp_path / "x", {"clips_per_style": 0}, seed=0)
    assert not (tmp_path / "x").exists()


def test_generation_is_fast() -> None:
    start = time.process_time()
    for seed in range(50):
        synthetic.generate_clip(("neutral", "tired", "zombie")[seed % 3], ("walk", "run")[seed % 2], seed, 6.0)
    assert time.process_time() - start < 5.0  # ~1 s on one core; loose for a busy CI machine


def test_growing_the_spec_keeps_existing_clips(tmp_path: Path) -> None:
    small = {"clips_per_style": 1, "styles": ["tired"], "actions": ["walk"], "seconds": 0.5, "subjects": 1}
    big = {**small, "clips_per_style": 2, "styles": ["neutral", "tired"], "actions": ["run", "walk"]}
    (row,) = synthetic.write_dataset(tmp_path / "small", small, seed=3)
    rows = synthetic.write_dataset(tmp_path / "big", big, seed=3)
    assert len(rows) == 8 and row["path"] in [r["path"] for r in rows]
    assert (tmp_path / "small" / row["path"]).read_bytes() == (tmp_path / "big" / row["path"]).read_bytes()
