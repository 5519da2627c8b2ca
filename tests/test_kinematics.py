"""Forward/inverse kinematics and resampling, with hand-checked values (rotation conversions: test_rotations)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from reslgan.mocap import bvh
from reslgan.mocap.kinematics import (
    end_site_positions,
    forward_kinematics,
    inverse_kinematics,
    motion_positions,
    positions_to_motion,
    resample,
)
from reslgan.mocap.skeleton import CANONICAL, Skeleton

LENGTHS = CANONICAL.bone_lengths()
SINGLE_CHILD_BONES = [j for j in range(1, 21) if len(CANONICAL.children(int(CANONICAL.parents[j]))) == 1]


def _bones(positions: np.ndarray) -> np.ndarray:
    return positions[:, 1:] - positions[:, CANONICAL.parents[1:]]


def _random_canonical_pose(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    quats = Rotation.random(n * 21, random_state=seed).as_quat().reshape(n, 21, 4)
    translations = np.broadcast_to(CANONICAL.offsets, (n, 21, 3)).copy()
    translations[:, 0] = rng.normal(scale=2.0, size=(n, 3))
    return quats, translations


def _fk_canonical(quats: np.ndarray, root: np.ndarray) -> np.ndarray:
    translations = np.broadcast_to(CANONICAL.offsets, quats.shape[:2] + (3,)).copy()
    translations[:, 0] = root
    return forward_kinematics(CANONICAL, quats, translations)[0]


def test_fk_three_joint_chain_known_positions():
    # root at (1, 2, 3) turned 90 deg about Z; joint 1 one metre up, turned 90 deg about Y;
    # joint 2 half a metre along x of joint 1, with an End Site 0.25 m further along x.
    skel = Skeleton(("a", "b", "c"), [-1, 0, 1], [[0, 0, 0], [0, 1.0, 0], [0.5, 0, 0]], {2: np.array([0.25, 0, 0])})
    quats = Rotation.from_euler("ZYX", [[[90, 0, 0], [0, 90, 0], [0, 0, 0]]], degrees=True).as_quat()
    translations = np.array([[[1.0, 2.0, 3.0], [0, 1.0, 0], [0.5, 0, 0]]])
    pos, glob = forward_kinematics(skel, quats, translations)
    # Rz90 takes y to -x: b = (1,2,3) + (-1,0,0). Ry90 takes x to -z, Rz90 keeps -z: c = b + (0,0,-0.5).
    np.testing.assert_allclose(pos[0], [[1, 2, 3], [0, 2, 3], [0, 2, 2.5]], atol=1e-12)
    expected_c = Rotation.from_euler("z", 90, degrees=True) * Rotation.from_euler("y", 90, degrees=True)
    assert abs(abs(np.dot(glob[0, 2], expected_c.as_quat())) - 1) < 1e-12
    ends = end_site_positions(skel, pos, glob)
    np.testing.assert_allclose(ends[2][0], [0, 2, 2.25], atol=1e-12)


def test_fk_rejects_wrong_shapes():
    with pytest.raises(ValueError, match=r"\(T, 21, 4\)"):
        forward_kinematics(CANONICAL, np.zeros((2, 20, 4)), np.zeros((2, 20, 3)))


def test_ik_round_trip_canonical_lengths():
    quats, translations = _random_canonical_pose(500, seed=7)
    target = _fk_canonical(quats, translations[:, 0])
    local, root = inverse_kinematics(target)
    np.testing.assert_allclose(root, target[:, 0])
    np.testing.assert_allclose(np.linalg.norm(local, axis=-1), 1.0, atol=1e-12)
    again = _fk_canonical(local, root)
    assert np.abs(again - target).max() < 1e-6
    assert np.abs(np.linalg.norm(_bones(again), axis=-1) - LENGTHS[1:]).max() < 1e-6
    # The same through the exported-clip path (Euler ZYX on the canonical skeleton).
    motion = positions_to_motion(target, fps=30.0, source="test")
    assert motion.skeleton is CANONICAL and motion.fps == 30.0 and motion.rotation_orders == ("ZYX",) * 21
    assert np.abs(motion_positions(motion) - target).max() < 1e-6


def test_ik_other_lengths_keeps_directions_and_canonical_lengths():
    quats, translations = _random_canonical_pose(300, seed=11)
    rng = np.random.default_rng(12)
    # Source-like target: every bone stretched by its own factor (0.5x .. 2x), same directions.
    stretch = rng.uniform(0.5, 2.0, size=(1, 21, 1))
    translations = translations * np.where(np.arange(21)[None, :, None] == 0, 1.0, stretch)
    skel = Skeleton(CANONICAL.names, CANONICAL.parents, CANONICAL.offsets * stretch[0])
    target = forward_kinematics(skel, quats, translations)[0]
    local, root = inverse_kinematics(target)
    out = _fk_canonical(local, root)
    bones_out, bones_target = _bones(out), _bones(target)
    assert np.abs(np.linalg.norm(bones_out, axis=-1) - LENGTHS[1:]).max() < 1e-6
    unit = lambda v: v / np.linalg.norm(v, axis=-1, keepdims=True)  # noqa: E731
    cos = np.sum(unit(bones_out) * unit(bones_target), axis=-1)
    single = [j - 1 for j in SINGLE_CHILD_BONES]
    assert cos[:, single].min() > 1 - 1e-9  # single-child bones: exactly the target direction
    # Root and Spine1 children are best fits of a rigid fan to a stretched one: close, not exact.
    assert cos.min() > 0.8


def test_ik_degenerate_input_no_nan():
    quats, translations = _random_canonical_pose(4, seed=5)
    target = _fk_canonical(quats, translations[:, 0])
    target[0] = 0.0  # every joint at the origin
    target[1, 2] = target[1, 1]  # zero-length thigh
    target[1, 15] = target[1, 14] = target[1, 13]  # collapsed arm
    target[1, 1] = target[1, 5]  # hips with no width
    # Lower leg exactly antiparallel to where the parent would carry it (knee bent 180 degrees).
    target[2, 3] = target[2, 1]  # foot back on the hip: the shin points back up the thigh
    local, root = inverse_kinematics(target)
    assert np.all(np.isfinite(local)) and np.all(np.isfinite(root))
    out = _fk_canonical(local, root)
    assert np.all(np.isfinite(out))
    assert np.abs(np.linalg.norm(_bones(out), axis=-1) - LENGTHS[1:]).max() < 1e-6
    np.testing.assert_allclose(local[0], np.tile([0, 0, 0, 1.0], (21, 1)), atol=1e-9)
    # The antiparallel bone still gets the target direction.
    d_out = out[2, 3] - out[2, 2]
    d_target = target[2, 3] - target[2, 2]
    assert np.dot(d_out, d_target) / np.linalg.norm(d_out) / np.linalg.norm(d_target) > 1 - 1e-9
    with pytest.raises(ValueError, match="NaN"):
        inverse_kinematics(np.full((1, 21, 3), np.nan))


def test_resample_halves_and_slerps_midpoints():
    n = 240
    axis = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    angles = np.radians(0.5 * np.arange(n))  # 0.5 degrees per frame at 120 fps
    quats = Rotation.from_rotvec(angles[:, None] * axis).as_quat()[:, None, :].repeat(2, axis=1)
    root = np.stack([np.arange(n) * 0.01, np.ones(n), np.zeros(n)], axis=-1)
    q60, r60 = resample(quats, root, 120.0, 60.0)
    assert q60.shape == (120, 2, 4) and r60.shape == (120, 3)
    np.testing.assert_allclose(np.abs(np.sum(q60 * quats[::2], axis=-1)), 1.0, atol=1e-12)
    np.testing.assert_allclose(r60, root[::2], atol=1e-12)
    # 120 -> 240 fps: every other output frame is a slerp midpoint: angle 0.5k + 0.25 degrees.
    q240, r240 = resample(quats, root, 120.0, 240.0)
    assert len(q240) == 2 * n - 1
    mid = Rotation.from_quat(q240[1::2, 0])
    np.testing.assert_allclose(np.degrees(mid.magnitude()), 0.5 * np.arange(n - 1) + 0.25, atol=1e-9)
    np.testing.assert_allclose(mid.as_rotvec() / mid.magnitude()[:, None], np.tile(axis, (n - 1, 1)), atol=1e-9)
    np.testing.assert_allclose(r240[1::2, 0], 0.01 * (np.arange(n - 1) + 0.5), atol=1e-12)
    # Output frames stay within the input's duration: 25 frames at 120 fps last 0.2 s -> 13 at 60.
    assert len(resample(quats[:25], root[:25], 120.0, 60.0)[0]) == 13
    assert len(resample(quats[:24], root[:24], 120.0, 60.0)[0]) == 12
    # Same rate: unchanged copy.
    same_q, same_r = resample(quats, root, 30.0, 30.0)
    assert np.array_equal(same_q, quats) and same_q is not quats


def test_positions_to_motion_survives_bvh_round_trip():
    quats, translations = _random_canonical_pose(20, seed=2)
    target = _fk_canonical(quats, translations[:, 0])
    motion = positions_to_motion(target, fps=60.0, source="rt")
    back = bvh.parse(bvh.dumps(motion), "rt.bvh")
    assert back.n_frames == 20 and back.skeleton.names == CANONICAL.names
    assert np.abs(motion_positions(back) - target).max() < 1e-4  # BVH keeps 6 decimals
