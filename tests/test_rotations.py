"""reslgan.mocap.rotations: the scalar-last convention, hand-checked values, and agreement with scipy's Rotation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from reslgan.mocap import rotations as R
from reslgan.mocap.motion import Motion, from_quaternions
from reslgan.mocap.skeleton import Skeleton

S = np.sqrt(0.5)
ORDERS = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]


def test_scalar_last_convention_and_hand_values():
    # 90 degrees about Z: (x, y, z, w) = (0, 0, sin 45, cos 45); it takes +X to +Y.
    qz = R.euler_to_quat(np.array([90.0]), "Z")
    np.testing.assert_allclose(qz, [0, 0, S, S], atol=1e-15)
    np.testing.assert_allclose(R.quat_to_matrix(qz), [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)
    np.testing.assert_allclose(R.quat_apply(qz, np.array([1.0, 0, 0])), [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(R.quat_apply(R.IDENTITY, np.array([1.0, 2, 3])), [1, 2, 3])
    # a * b applies b first: (Rz90 * Rx90) takes +Y to +Z (Rx90), then keeps it (Rz90).
    qx = R.euler_to_quat(np.array([np.pi / 2]), "X", degrees=False)
    np.testing.assert_allclose(R.quat_apply(R.quat_multiply(qz, qx), np.array([0, 1.0, 0])), [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(R.quat_to_euler(R.quat_multiply(qz, qx), "ZYX"), [90, 0, 90], atol=1e-12)
    # Euler "ZYX" is intrinsic, first letter outermost: the same as the product Rz * Ry * Rx.
    qy = R.euler_to_quat(np.array([30.0]), "Y")
    np.testing.assert_allclose(R.euler_to_quat(np.array([90.0, 30.0, 90.0]), "ZYX"),
                               R.quat_multiply(R.quat_multiply(qz, qy), qx), atol=1e-15)  # fmt: skip


@pytest.mark.parametrize("order", ORDERS + ["X", "YZ", "zx"])
def test_euler_to_quat_matches_scipy(order):
    euler = np.random.default_rng(1).uniform(-180, 180, size=(50, 10, len(order)))
    ours = R.euler_to_quat(euler, order)
    ref = Rotation.from_euler(order.upper(), euler.reshape(-1, len(order)), degrees=True).as_quat()
    assert ours.shape == (50, 10, 4)
    np.testing.assert_allclose(np.abs(np.sum(ours.reshape(-1, 4) * ref, axis=-1)), 1.0, atol=1e-12)
    radians = R.euler_to_quat(np.radians(euler), order, degrees=False)
    np.testing.assert_allclose(np.abs(np.sum(radians * ours, axis=-1)), 1.0, atol=1e-12)


@pytest.mark.parametrize("order", ORDERS)
def test_quat_to_euler_round_trip(order):
    euler = np.random.default_rng(2).uniform(-80, 80, size=(40, 3, 3))  # away from gimbal lock
    back = R.quat_to_euler(R.euler_to_quat(euler, order), order)
    assert back.shape == (40, 3, 3)
    np.testing.assert_allclose(back, euler, atol=1e-10)


def test_matrix_quat_round_trip_including_half_turns():
    quats = Rotation.random(2000, random_state=3).as_quat()
    half_turns = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [0.6, 0.8, 0, 0]], dtype=float)
    quats = np.concatenate([quats, half_turns])
    mats = R.quat_to_matrix(quats)
    np.testing.assert_allclose(mats, Rotation.from_quat(quats).as_matrix(), atol=1e-12)
    back = R.matrix_to_quat(mats)
    np.testing.assert_allclose(np.abs(np.sum(back * quats, axis=-1)), 1.0, atol=1e-12)
    assert np.all(back[:, 3] >= 0)
    # Leading axes are kept; the quaternions are normalised first.
    np.testing.assert_allclose(R.quat_to_matrix(3.0 * quats[:6].reshape(2, 3, 4)), mats[:6].reshape(2, 3, 3, 3))
    assert R.matrix_to_quat(mats[:6].reshape(3, 2, 3, 3)).shape == (3, 2, 4)


def test_quat_to_matrix_gives_nan_not_an_error_for_bad_input():
    # FK of a clip with NaN channels must give NaN positions (rejected later with a clear message).
    with np.errstate(invalid="ignore"):  # 0 / 0, as numpy warns
        mats = R.quat_to_matrix(np.array([[0.0, 0.0, 0.0, 0.0], [np.nan, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 2.0]]))
    assert np.isnan(mats[:2]).all()
    np.testing.assert_allclose(mats[2], np.eye(3))
    assert R.quat_to_matrix(np.zeros((0, 4))).shape == (0, 3, 3)


def test_apply_inverse_and_multiply_match_scipy():
    a = Rotation.random(300, random_state=4)
    b = Rotation.random(300, random_state=5)
    v = np.random.default_rng(6).normal(size=(300, 3))
    qa, qb = a.as_quat(), b.as_quat()
    np.testing.assert_allclose(R.quat_apply(qa, v), a.apply(v), atol=1e-12)
    np.testing.assert_allclose(R.quat_apply(qa, v[0]), a.apply(v[0]), atol=1e-12)  # one vector, many rotations
    ab = R.quat_multiply(qa, qb)
    np.testing.assert_allclose(np.abs(np.sum(ab * (a * b).as_quat(), axis=-1)), 1.0, atol=1e-12)
    identity = R.quat_multiply(qa, R.quat_inverse(qa))
    np.testing.assert_allclose(np.abs(identity), np.tile(R.IDENTITY, (300, 1)), atol=1e-12)


def test_slerp_midpoint_and_short_way():
    a = Rotation.from_euler("y", 170, degrees=True).as_quat()
    b = -Rotation.from_euler("y", -170, degrees=True).as_quat()  # same as -170, other hemisphere
    mid = Rotation.from_quat(R.slerp(a[None], b[None], np.array([0.5]))[0])
    assert np.degrees(mid.magnitude()) == pytest.approx(180.0, abs=1e-6)  # through 180, not through 0
    same = R.slerp(a[None], a[None], np.array([0.3]))[0]
    np.testing.assert_allclose(np.abs(np.dot(same, a)), 1.0, atol=1e-12)
    # A quarter of the way from 0 to 80 degrees about X is 20 degrees.
    q = R.slerp(R.IDENTITY[None], R.euler_to_quat(np.array([[80.0]]), "X"), np.array([0.25]))
    np.testing.assert_allclose(R.quat_to_euler(q, "XYZ"), [[20.0, 0, 0]], atol=1e-12)


def test_quat_log_and_mean_match_scipy():
    rng = np.random.default_rng(3)
    q = Rotation.random(50, random_state=4).as_quat()
    q[::2] *= -1  # either sign is the same rotation
    assert np.allclose(R.quat_log(q), Rotation.from_quat(q).as_rotvec(), atol=1e-9)
    assert np.allclose(R.quat_log(np.tile(R.IDENTITY, (3, 1))), 0.0)
    near = Rotation.from_rotvec(np.array([0.1, -0.2, 0.05]) + rng.normal(0, 0.02, (40, 3))).as_quat()
    near[::3] *= -1
    mean = Rotation.from_quat(near).mean().as_quat()
    assert abs(abs(np.dot(R.quat_mean(near), mean)) - 1) < 1e-6  # within 0.2 degree of scipy's mean


@pytest.mark.parametrize("axis", ["X", "Y", "Z"])
def test_rotate_about_matches_scipy(axis):
    angle = np.random.default_rng(7).uniform(-np.pi, np.pi, 100)
    v = np.random.default_rng(8).normal(size=(100, 3))
    rot = Rotation.from_euler(axis, angle[:, None])
    np.testing.assert_allclose(R.rotate_about(v, angle, axis), rot.apply(v), atol=1e-12)
    # One vector against many angles (the synthetic feet), and one angle for many vectors.
    np.testing.assert_allclose(R.rotate_about(v[0], angle, axis), rot.apply(v[0]), atol=1e-12)
    np.testing.assert_allclose(R.rotate_about(v, angle[0], axis), Rotation.from_euler(axis, angle[0]).apply(v),
                               atol=1e-12)  # fmt: skip


def test_rotate_about_y_turns_forward_to_left():
    # About +Y, +Z (forward) turns toward +X (the character's left): heading h faces (sin h, 0, cos h).
    np.testing.assert_allclose(R.rotate_about(np.array([0, 0, 1.0]), np.pi / 2, "Y"), [1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(R.rotate_about(np.array([0, 0, 1.0]), 0.3, "y"), [np.sin(0.3), 0, np.cos(0.3)])


@pytest.mark.parametrize("axes", ["XY", "YZ", "ZX", "YX"])
def test_two_vector_frame(axes):
    rng = np.random.default_rng(9)
    primary, secondary = rng.normal(size=(50, 3)), rng.normal(size=(50, 3))
    frame, ok = R.two_vector_frame(primary, secondary, axes)
    assert ok.all()
    np.testing.assert_allclose(frame @ np.swapaxes(frame, -1, -2), np.broadcast_to(np.eye(3), (50, 3, 3)), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(frame), 1.0, atol=1e-12)  # right-handed
    first, second = ("XYZ".index(a) for a in axes)
    unit = primary / np.linalg.norm(primary, axis=-1, keepdims=True)
    np.testing.assert_allclose(frame[:, :, first], unit, atol=1e-12)
    assert np.all(np.sum(frame[:, :, second] * secondary, axis=-1) > 0)  # toward the secondary vector
    # Hand value: x = +Z, y toward +X gives the frame with columns (0,0,1), (1,0,0), (0,1,0).
    f, _ = R.two_vector_frame(np.array([[0, 0, 2.0]]), np.array([[1.0, 0, 1]]))
    np.testing.assert_allclose(f[0], [[0, 1, 0], [0, 0, 1], [1, 0, 0]], atol=1e-15)


def test_two_vector_frame_degenerate_is_identity():
    frame, ok = R.two_vector_frame(np.array([[0.0, 0, 0], [1, 0, 0]]), np.array([[0, 1.0, 0], [2, 0, 0]]))
    assert not ok.any()  # a zero vector, and two parallel ones
    np.testing.assert_array_equal(frame, np.broadcast_to(np.eye(3), (2, 3, 3)))


def test_cross_and_normalise():
    rng = np.random.default_rng(10)
    a, b = rng.normal(size=(1000, 3)), rng.normal(size=(1000, 3))
    np.testing.assert_array_equal(R.cross(a, b), np.cross(a, b))  # bit for bit: the synthetic clips rely on it
    unit, ok = R.normalise(np.array([[3.0, 4.0, 0.0], [0.0, 0.0, 1e-12]]))
    np.testing.assert_allclose(unit, [[0.6, 0.8, 0.0], [0.0, 0.0, 0.0]])
    assert ok.tolist() == [True, False]


def test_motion_rotations_mixed_orders_and_export():
    skel = Skeleton(("root", "a", "b"), [-1, 0, 1], np.zeros((3, 3)))
    euler = np.random.default_rng(11).uniform(-60, 60, size=(5, 3, 3))
    orders = ("ZYX", "XYZ", "YZX")
    channels = (("Xposition", "Yposition", "Zposition", "Zrotation", "Yrotation", "Xrotation"),
                ("Xrotation", "Yrotation", "Zrotation"), ("Yrotation", "Zrotation", "Xrotation"))  # fmt: skip
    motion = Motion(skel, channels, orders, euler, np.zeros((5, 3, 3)), 30.0)
    quats = motion.rotations()
    for j, order in enumerate(orders):
        ref = Rotation.from_euler(order, euler[:, j], degrees=True).as_quat()
        np.testing.assert_allclose(np.abs(np.sum(quats[:, j] * ref, axis=-1)), 1.0, atol=1e-12)
    np.testing.assert_array_equal(motion.rotations(np.array([2, 0])), quats[:, [2, 0]])
    # Back to Euler ZYX for export: the same rotations.
    out = from_quaternions(skel, quats, np.zeros((5, 3)), 30.0, order="ZYX")
    assert out.rotation_orders == ("ZYX",) * 3 and out.channels[1] == ("Zrotation", "Yrotation", "Xrotation")
    np.testing.assert_allclose(np.abs(np.sum(out.rotations() * quats, axis=-1)), 1.0, atol=1e-12)
