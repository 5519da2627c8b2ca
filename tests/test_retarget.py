"""Retargeting every real clip in ../shared/mocap onto the canonical skeleton, family detection,
joint maps and the MB-2010 T-pose frame."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from reslgan.mocap import bvh, retarget
from reslgan.mocap.kinematics import motion_positions
from reslgan.mocap.retarget import FAMILIES, RetargetError, detect_family, drop_tpose_frame, load_joint_map
from reslgan.mocap.skeleton import CANONICAL, CANONICAL_NAMES, Skeleton, canonical_leg_length

REPO = Path(__file__).resolve().parents[1]
EXAMPLE_MAP = REPO / "docs" / "joint_map_example.yaml"
LENGTHS = CANONICAL.bone_lengths()

#: MANIFEST.tsv `skeleton` column -> family name.
MANIFEST_FAMILY = {
    "cmu_mb2010_31j": "cmu_mb2010_31j",
    "cmu_mb2010_31j(xia_retarget)": "cmu_mb2010_31j",
    "m21_cmu21j": "cmu_m21",
    "cmu_daz_friendly": "cmu_daz_friendly",
    "bandai_22j": "bandai_22j",
    "iclone_cc_base": "iclone_cc_base",
}
#: Folders whose frame 0 is a synthetic rest pose added by Hahne's conversion.
TPOSE_FOLDERS = ("cmu/mb2010/", "cmu/daz/")
FORWARD_ACTIONS = {"walk", "run", "dash", "turn"}
FPS = 30.0  # all-files checks at 30 fps: Bandai native, the rest resampled (cheaper than 60)


@pytest.fixture(scope="module")
def all_results(shared_mocap, shared_manifest):
    """Every manifest clip: read, T-pose dropped, retargeted to ``FPS``."""
    out = []
    for row in shared_manifest:
        motion = bvh.read(shared_mocap / row["relpath"])
        trimmed = drop_tpose_frame(motion)
        result = retarget.retarget(trimmed, fps=FPS)
        out.append((row, motion, trimmed, result))
    return out


def test_every_file_detects_its_family(all_results):
    assert len(all_results) == 944
    wrong = [
        (row["relpath"], detect_family(m.skeleton), row["skeleton"])
        for row, m, _, res in all_results
        if detect_family(m.skeleton) != MANIFEST_FAMILY[row["skeleton"]] or res.family != detect_family(m.skeleton)
    ]
    assert not wrong


def test_every_file_canonical_bone_lengths_and_frames(all_results):
    bad = []
    for row, _, trimmed, res in all_results:
        p = res.positions
        expected_frames = int(np.floor((trimmed.n_frames - 1) / round(trimmed.fps) * FPS + 1e-6)) + 1
        bones = np.linalg.norm(p[:, 1:] - p[:, CANONICAL.parents[1:]], axis=-1)
        if (
            p.dtype != np.float64
            or p.shape != (expected_frames, 21, 3)
            or not np.all(np.isfinite(p))
            or np.abs(bones - LENGTHS[1:]).max() > 1e-6
            or res.fps != FPS
        ):
            bad.append(row["relpath"])
    assert not bad


def test_every_file_plausible_heights(all_results):
    """Y up, metres: hips at standing height, feet reach the floor, head above hips."""
    bad = []
    for row, _, _, res in all_results:
        p = res.positions
        hips = np.median(p[:, 0, 1])
        feet = np.minimum(p[:, 3, 1], p[:, 7, 1])
        hips_over_feet = np.median(p[:, 0, 1] - feet)
        head_up = np.median(p[:, 12, 1] - p[:, 0, 1])
        # 1.25: iClone 003_01 walks over raised uneven terrain (hips 1.2 m, lower foot >= 0.15 m).
        if not (0.7 < hips < 1.25 and 0.7 < hips_over_feet < 1.0 and -0.1 < feet.min() < 0.2 and head_up > 0.15):
            bad.append((row["relpath"], round(hips, 3), round(hips_over_feet, 3), round(feet.min(), 3)))
    assert not bad


def test_every_file_faces_and_travels_forward(all_results):
    """Facing is +Z-forward / left +X consistent: toes point forward; walks move along the facing."""
    bad = []
    for row, _, _, res in all_results:
        p = res.positions
        forward = np.cross(p[:, 1] - p[:, 5], [0.0, 1.0, 0.0])
        forward /= np.linalg.norm(forward, axis=-1, keepdims=True)
        # Toes point forward while they are on the floor (in flight a running foot may point back).
        toe_cos = []
        for foot, toe in ((3, 4), (7, 8)):
            stance = p[:, toe, 1] < p[:, toe, 1].min() + 0.03
            v = (p[:, toe] - p[:, foot])[stance] * [1.0, 0.0, 1.0]
            toe_cos.append(np.median(np.sum(v * forward[stance], axis=-1) / np.linalg.norm(v, axis=-1)))
        toe_cos = min(toe_cos)
        step = np.diff(p[:, 0], axis=0)
        step[:, 1] = 0
        travel = np.sum(step * forward[1:]) / max(np.linalg.norm(step, axis=-1).sum(), 1e-12)
        action = row["action"]
        if toe_cos < 0.3 or (action in FORWARD_ACTIONS and travel < 0.4) or (action == "walk-back" and travel > -0.4):
            bad.append((row["relpath"], action, round(toe_cos, 2), round(travel, 2)))
    assert not bad


def test_scale_matches_units(all_results):
    """Metres per source unit: CMU units (~0.056 m), Bandai / Daz / iClone / m21 content clips cm."""
    by_family: dict[str, set[float]] = {}
    for row, _, _, res in all_results:
        by_family.setdefault(res.family, set()).add(round(res.scale, 4))
        if row["relpath"].startswith(("cmu/mb2010/", "styled/xia_cmu31/")):
            assert 0.045 < res.scale < 0.06, row["relpath"]
        if row["relpath"].startswith(("styled/bandai", "cmu/iclone_cc/", "cmu/daz/")):
            assert 0.007 < res.scale < 0.011, row["relpath"]
    assert by_family["bandai_22j"] == {0.0098}  # one rig for all 916 files
    assert by_family["cmu_m21"] == {0.0094, 0.0531}  # the m21 folder mixes cm and CMU units


def test_tpose_frame_dropped_only_where_hahne_added_it(all_results):
    for row, motion, trimmed, _ in all_results:
        if row["relpath"].startswith(TPOSE_FOLDERS):
            assert trimmed.n_frames == motion.n_frames - 1, row["relpath"]
            assert np.array_equal(trimmed.euler, motion.euler[1:])
        else:
            assert trimmed.n_frames == motion.n_frames, row["relpath"]


def test_drop_tpose_frame_12_01_and_xia(shared_mocap):
    walk = bvh.read(shared_mocap / "cmu/mb2010/12_01.bvh")
    frame0 = walk.euler[0]
    assert np.all(frame0 == np.round(frame0)) and walk.euler[0, 0].tolist() == [0, 0, 0]
    assert walk.euler[0, walk.skeleton.index("LeftUpLeg")].tolist() == [-21, 0, 0]
    trimmed = drop_tpose_frame(walk)
    assert trimmed.n_frames == walk.n_frames - 1 == 523
    assert np.array_equal(trimmed.euler, walk.euler[1:])
    assert np.array_equal(trimmed.translations, walk.translations[1:])
    assert drop_tpose_frame(trimmed).n_frames == 523  # the next frame is real motion
    xia = bvh.read(shared_mocap / "styled/xia_cmu31/angry_13_000.bvh")
    kept = drop_tpose_frame(xia)
    assert kept.n_frames == xia.n_frames == 140 and np.array_equal(kept.euler, xia.euler)


def test_resampling_happens_on_source_rotations_before_fk(shared_mocap):
    walk = drop_tpose_frame(bvh.read(shared_mocap / "cmu/mb2010/12_01.bvh"))
    at120 = retarget.retarget(walk, fps=120.0)
    at60 = retarget.retarget(walk, fps=60.0)
    assert len(at120.positions) == 523 and len(at60.positions) == 262
    np.testing.assert_allclose(at60.positions, at120.positions[::2], atol=1e-9)
    # A CMU trial captured at 60 fps although its file says 120: fps_in corrects it.
    true60 = retarget.retarget(walk, fps=60.0, fps_in=60.0)
    np.testing.assert_allclose(true60.positions, at120.positions, atol=1e-9)
    # 60 -> 30 on the m21 cut, at its odd 59.999 fps from the file.
    zombie = bvh.read(shared_mocap / "styled/bfa_m21/ZOMBIE.bvh")
    assert len(retarget.retarget(zombie, fps=30.0).positions) == 256


def test_bandai_root_follows_hips_not_joint_root(shared_mocap):
    path = shared_mocap / "styled/bandai2/dataset-2_walk_normal_015.bvh"
    motion = bvh.read(path)
    res = retarget.retarget(motion, fps=30.0)  # native rate: frames correspond one to one
    src = motion_positions(motion)
    s = res.scale
    legs = [motion.skeleton.index(n) for n in ("UpperLeg_L", "UpperLeg_R")]
    hips_mid = 0.5 * (src[:, legs[0]] + src[:, legs[1]]) * s
    np.testing.assert_allclose(0.5 * (res.positions[:, 1] + res.positions[:, 5]), hips_mid, atol=1e-9)
    hips = src[:, motion.skeleton.index("Hips")] * s
    assert np.linalg.norm(res.positions[:, 0] - hips, axis=-1).max() < 0.12  # near the Bandai Hips joint
    assert np.abs(src[:, 0]).max() == 0.0  # joint_Root itself never moves


def test_family_by_name_and_example_joint_map_equal_auto(shared_mocap):
    path = shared_mocap / "styled/bandai1/dataset-1_walk_proud_001.bvh"
    motion = bvh.read(path)
    auto = retarget.retarget(motion)
    named = retarget.retarget(motion, skeleton="bandai_22j")
    assert load_joint_map(EXAMPLE_MAP) == FAMILIES["bandai_22j"]
    mapped = retarget.retarget(motion, skeleton=EXAMPLE_MAP)
    as_dict = retarget.retarget(motion, skeleton=dict(FAMILIES["bandai_22j"]))
    assert auto.family == named.family == "bandai_22j"
    assert mapped.family == "custom:joint_map_example.yaml" and as_dict.family == "custom"
    for other in (named, mapped, as_dict):
        np.testing.assert_allclose(other.positions, auto.positions, atol=1e-12)


def test_custom_map_turns_z_up_data_to_y_up(shared_mocap):
    motion = bvh.read(shared_mocap / "styled/bfa_m21/content_walk.bvh")
    y_up = retarget.retarget(motion, skeleton=dict(FAMILIES["cmu_m21"]))
    to_z_up = Rotation.from_euler("x", 90, degrees=True)  # y -> z
    root = to_z_up * Rotation.from_euler(motion.rotation_orders[0], motion.euler[:, 0], degrees=True)
    euler = motion.euler.copy()
    euler[:, 0] = root.as_euler(motion.rotation_orders[0], degrees=True)
    translations = motion.translations.copy()
    translations[:, 0] = to_z_up.apply(translations[:, 0])
    z_up = dataclasses.replace(motion, euler=euler, translations=translations)
    assert np.median(motion_positions(z_up)[:, 0, 2]) > 80  # hips ~0.9 m up +Z, in cm
    np.testing.assert_allclose(retarget.retarget(z_up, skeleton=dict(FAMILIES["cmu_m21"])).positions,
                               y_up.positions, atol=1e-9)  # fmt: skip


def _renamed(motion, renames: dict[str, str]):
    names = tuple(renames.get(n, n) for n in motion.skeleton.names)
    skel = Skeleton(names, motion.skeleton.parents, motion.skeleton.offsets, motion.skeleton.end_sites)
    return dataclasses.replace(motion, skeleton=skel)


def test_unknown_skeleton_names_missing_joints_and_joint_map_option(shared_mocap):
    walk = bvh.read(shared_mocap / "cmu/mb2010/12_01.bvh")
    odd = _renamed(walk, {"Spine1": "Chest2", "LeftHandIndex1": "LFingers"})
    with pytest.raises(RetargetError) as info:
        detect_family(odd.skeleton)
    msg = str(info.value)
    assert info.value.missing == ("Spine1", "LeftHandIndex1")
    assert "cmu_mb2010_31j" in msg and "Spine1" in msg and "LeftHandIndex1" in msg
    assert "--skeleton joint-map.yaml" in msg and "`skeleton`" in msg
    with pytest.raises(RetargetError, match=r"12_01\.bvh.*Spine1.*LeftHandIndex1.*--skeleton"):
        retarget.retarget(odd)
    # Fixed by a joint map: same result as the original names.
    fixed = dict(FAMILIES["cmu_mb2010_31j"], Spine1="Chest2", LeftHandIndex1="LFingers")
    np.testing.assert_allclose(
        retarget.retarget(odd, skeleton=fixed).positions, retarget.retarget(walk).positions, atol=1e-12
    )
    # A joint map naming joints the file lacks.
    bad = dict(FAMILIES["cmu_mb2010_31j"], Head="Skull", LeftHandIndex1="LeftHand/end")
    with pytest.raises(RetargetError) as info:
        retarget.retarget(walk, skeleton=bad)
    assert info.value.missing == ("Head", "LeftHandIndex1") and "'Skull'" in str(info.value)
    with pytest.raises(RetargetError, match="unknown skeleton 'cmu_42'"):
        retarget.retarget(walk, skeleton="cmu_42")


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "map.yaml"
    path.write_text(text)
    return path


def test_load_joint_map_errors(tmp_path):
    good = {n: n for n in CANONICAL_NAMES}
    lines = [f"{k}: {v}" for k, v in good.items()]
    assert load_joint_map(_write(tmp_path, "\n".join(lines))) == good

    path = _write(tmp_path, "\n".join(lines[:-2] + ["Chest: Spine2"]))
    with pytest.raises(RetargetError) as info:
        load_joint_map(path)
    msg = str(info.value)
    assert str(path) in msg and "missing canonical joint(s): RightHand, RightHandIndex1" in msg
    assert "unknown key(s): Chest" in msg and info.value.missing == ("RightHand", "RightHandIndex1")

    with pytest.raises(RetargetError, match=r"value\(s\) not a joint name.*Head, LeftArm"):
        load_joint_map(_write(tmp_path, "\n".join(lines).replace("Head: Head", "Head: 3").replace(
            "LeftArm: LeftArm", "LeftArm:")))  # fmt: skip
    with pytest.raises(RetargetError, match="must be a mapping"):
        load_joint_map(_write(tmp_path, "- Hips\n- Spine\n"))
    with pytest.raises(RetargetError, match=r"map\.yaml:3: joint map is not valid YAML"):
        load_joint_map(_write(tmp_path, "Hips: Hips\nSpine: Spine\n  Head: [x\n"))
    with pytest.raises(RetargetError, match="cannot read joint map"):
        load_joint_map(tmp_path / "absent.yaml")


def test_retarget_5000_frame_cmu_clip_is_fast(shared_mocap):
    motion = drop_tpose_frame(bvh.read(shared_mocap / "cmu/mb2010/13_29.bvh"))
    long = dataclasses.replace(
        motion, euler=np.concatenate([motion.euler, motion.euler[:408]]),
        translations=np.concatenate([motion.translations, motion.translations[:408]]),
    )  # fmt: skip
    assert long.n_frames == 5000
    retarget.retarget(long, fps=60.0)  # warm caches
    start = time.process_time()  # CPU time: other jobs on a busy machine do not count
    res = retarget.retarget(long, fps=60.0)
    elapsed = time.process_time() - start
    assert len(res.positions) == 2500
    assert elapsed < 1.0, f"{elapsed:.3f} s"  # ~0.12 s measured on an idle machine


def test_leg_scale_gives_canonical_leg(shared_mocap):
    motion = bvh.read(shared_mocap / "cmu/iclone_cc/002_01.bvh")
    res = retarget.retarget(motion)
    src = motion_positions(motion)
    idx = [motion.skeleton.index(f"CC_Base_{s}_{j}") for s in "LR" for j in ("Thigh", "Calf", "Foot")]
    leg = np.linalg.norm(src[:, idx[0]] - src[:, idx[1]], axis=-1) + np.linalg.norm(
        src[:, idx[1]] - src[:, idx[2]], axis=-1
    )
    leg_r = np.linalg.norm(src[:, idx[3]] - src[:, idx[4]], axis=-1) + np.linalg.norm(
        src[:, idx[4]] - src[:, idx[5]], axis=-1
    )
    assert res.scale * np.median(0.5 * (leg + leg_r)) == pytest.approx(canonical_leg_length(), rel=1e-9)
