"""Features: constructed walks with known velocities, exact encode/decode round trips, facing,
contacts and skating on synthetic feet, the torch twins, and round trips on real mocap."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.ndimage import gaussian_filter1d
from scipy.spatial.transform import Rotation

from reslgan.data import features as feat
from reslgan.mocap.skeleton import CANONICAL
from reslgan.train import features_torch as ft

FPS = 60.0


def tpose() -> np.ndarray:
    """Canonical T-pose world positions (21, 3): offsets accumulated down the tree, Hips above the
    origin at the height that puts the lowest joint on y = 0."""
    pos = np.zeros((21, 3))
    for j in range(1, 21):
        pos[j] = pos[CANONICAL.parents[j]] + CANONICAL.offsets[j]
    pos[:, 1] -= pos[:, 1].min()
    return pos


def yaw(poses: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """(T, J, 3) poses rotated about +Y by heading (T,) with scipy (independent of features.rotate_y)."""
    t, j = poses.shape[:2]
    rot = Rotation.from_rotvec(np.repeat(np.outer(heading, [0.0, 1.0, 0.0]), j, axis=0))
    return rot.apply(poses.reshape(-1, 3)).reshape(t, j, 3)


def place(pose: np.ndarray, heading: np.ndarray, root_xz: np.ndarray) -> np.ndarray:
    """A (21, 3) pose (root at x = z = 0, facing +Z) rotated by heading (T,) and moved to root_xz (T, 2)."""
    world = yaw(np.broadcast_to(pose, (len(heading), 21, 3)), heading)
    world[..., 0] += root_xz[:, None, 0]
    world[..., 2] += root_xz[:, None, 1]
    return world


def constructed_walk(v: float = 1.2, omega: float = 0.6, n_straight: int = 120, n_circle: int = 240):
    """T-pose walking along +Z at v m/s, then a left circle at omega rad/s (facing the tangent)."""
    t = np.arange(n_straight + n_circle)
    heading = np.where(t < n_straight, 0.0, omega * (t - n_straight) / FPS)
    z1 = v * n_straight / FPS
    r = v / omega
    x = np.where(t < n_straight, 0.0, r * (1.0 - np.cos(heading)))
    z = np.where(t < n_straight, v * t / FPS, z1 + r * np.sin(heading))
    return place(tpose(), heading, np.stack([x, z], axis=1)), heading


def smooth_random_motion(rng: np.random.Generator, n: int = 240, speed: float = 1.5, turn: float = 2.0):
    """A jittering T-pose on a random smooth path with random smooth turning (any heading range)."""
    pose = tpose()[None] + gaussian_filter1d(rng.normal(0, 0.3, (n, 21, 3)), 8, axis=0)
    heading = rng.uniform(-np.pi, np.pi) + np.cumsum(gaussian_filter1d(rng.normal(0, turn, n), 10)) / FPS * 5
    step = gaussian_filter1d(rng.normal(0, speed, (n, 2)), 10, axis=0) * 5 / FPS
    root = rng.uniform(-5, 5, 2) + np.cumsum(step, axis=0)
    world = yaw(pose, heading)
    world[..., [0, 2]] += root[:, None]
    return world


def test_tpose_faces_plus_z_and_encodes_its_offsets():
    pos = place(tpose(), np.zeros(10), np.zeros((10, 2)))
    f = feat.encode(pos, FPS)
    np.testing.assert_allclose(feat.headings(pos, FPS), 0.0, atol=1e-12)
    expected = tpose() - [tpose()[0, 0], 0.0, tpose()[0, 2]]
    local = f[:, :63].reshape(-1, 21, 3)
    np.testing.assert_allclose(local, np.broadcast_to(expected, (10, 21, 3)), atol=1e-12)
    np.testing.assert_allclose(f[:, 63:], 0.0, atol=1e-12)
    assert f.shape == (10, 66) and f.dtype == np.float64


def test_constructed_walk_velocities():
    v, omega, n1 = 1.2, 0.6, 120
    pos, heading = constructed_walk(v, omega, n1)
    f = feat.encode(pos, FPS)
    margin = int(np.ceil(4 * feat.FACING_SIGMA_S * FPS)) + 1  # smoothing blurs the straight->circle corner
    straight = slice(0, n1 - margin)
    circle = slice(n1 + margin, len(pos) - margin)
    # straight: exactly 1.2 m/s forward, no sideways, no turning
    np.testing.assert_allclose(f[straight, 64], v, atol=1e-9)
    np.testing.assert_allclose(f[straight, 65], 0.0, atol=1e-9)
    np.testing.assert_allclose(f[straight, 63], 0.0, atol=1e-9)
    # circle: the exact chord of a frame step, in the frame's local frame
    d = omega / FPS
    r = v / omega
    np.testing.assert_allclose(f[circle, 63], omega, atol=1e-9)
    np.testing.assert_allclose(f[circle, 64], r * np.sin(d) * FPS, atol=1e-9)  # ~1.19999 m/s
    np.testing.assert_allclose(f[circle, 65], 2 * r * np.sin(d / 2) ** 2 * FPS, atol=1e-9)  # ~+0.006 (left)
    np.testing.assert_allclose(feat.headings(pos, FPS)[circle], feat.wrap_angle(heading[circle]), atol=1e-9)
    # local positions are the T-pose relative to the Hips' floor projection, on every frame
    expected = tpose() - [tpose()[0, 0], 0.0, tpose()[0, 2]]
    for part in (straight, circle):
        local = f[part, :63].reshape(-1, 21, 3)
        np.testing.assert_allclose(local, np.broadcast_to(expected, local.shape), atol=1e-9)
    # the last frame repeats T-2's velocities
    np.testing.assert_array_equal(f[-1, 63:], f[-2, 63:])


def test_walk_round_trip():
    pos, _ = constructed_walk()
    f = feat.encode(pos, FPS)
    start = feat.root_start(pos, FPS)
    assert np.abs(feat.decode(f, FPS, start) - pos).max() < 1e-9
    assert np.abs(feat.decode(f.astype(np.float32), FPS, start) - pos).max() < 1e-3


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_round_trip_float64_and_float32(seed):
    rng = np.random.default_rng(seed)
    pos = smooth_random_motion(rng, n=240, speed=3.0, turn=3.0)  # 4 s at 60 fps, fast and turning
    f = feat.encode(pos, FPS)
    start = feat.root_start(pos, FPS)
    err64 = np.abs(feat.decode(f, FPS, start) - pos).max()
    err32 = np.abs(feat.decode(f.astype(np.float32), FPS, start) - pos).max()
    assert err64 < 1e-9
    assert err32 < 1e-3
    # the float32 drift is tiny (measured ~1e-7 m), far inside the millimetre budget
    assert err32 < 1e-5


def test_decode_without_start_is_origin_facing_z_and_batches():
    rng = np.random.default_rng(3)
    pos = np.stack([smooth_random_motion(rng, n=50) for _ in range(2)])
    f = np.stack([feat.encode(p, FPS) for p in pos])
    out = feat.decode(f, FPS)
    assert out.shape == (2, 50, 21, 3)
    np.testing.assert_allclose(out[:, 0, 0, [0, 2]], 0.0, atol=1e-12)
    np.testing.assert_allclose(out[1], feat.decode(f[1], FPS), atol=1e-12)
    starts = np.stack([feat.root_start(p, FPS) for p in pos])
    assert np.abs(feat.decode(f, FPS, starts) - pos).max() < 1e-9


@pytest.mark.parametrize("angle", [0.3, -1.2, 2.5, np.pi - 1e-3, -np.pi + 1e-3])
def test_facing_of_rotated_character(angle):
    n = 20
    pos = place(tpose(), np.full(n, angle), np.tile([1.5, -2.0], (n, 1)))
    np.testing.assert_allclose(feat.headings(pos, FPS), angle, atol=1e-12)
    start = feat.root_start(pos, FPS)
    np.testing.assert_allclose(start, [1.5, -2.0, angle], atol=1e-12)
    f = feat.encode(pos, FPS)
    expected = tpose() - [tpose()[0, 0], 0.0, tpose()[0, 2]]
    np.testing.assert_allclose(f[:, :63].reshape(n, 21, 3), np.broadcast_to(expected, (n, 21, 3)), atol=1e-12)


def test_rotate_y_matches_scipy():
    rng = np.random.default_rng(4)
    v, a = rng.normal(size=(50, 3)), rng.uniform(-4, 4, 50)
    reference = Rotation.from_rotvec(np.outer(a, [0, 1, 0])).apply(v)
    np.testing.assert_allclose(feat.rotate_y(v, a), reference, atol=1e-12)


def test_facing_smoothing_is_fps_independent():
    """Sigma is in seconds: the same quick turn sampled at 30 and 120 fps gives the same headings."""
    def turn(fps):
        t = np.arange(int(2 * fps)) / fps
        h = 1.5 * (1 + np.tanh((t - 1.0) / 0.05)) / 2  # a 1.5 rad turn over ~0.2 s around t = 1 s
        return feat.headings(place(tpose(), h, np.zeros((len(t), 2))), fps), h
    (h30, raw30), (h120, _) = turn(30.0), turn(120.0)
    np.testing.assert_allclose(h30, h120[::4], atol=1e-4)
    assert np.abs(h30 - raw30).max() > 0.1  # it was smoothed
    unsmoothed = feat.headings(place(tpose(), raw30, np.zeros((60, 2))), 30.0, facing_sigma_s=0.0)
    np.testing.assert_allclose(unsmoothed, raw30, atol=1e-12)


def test_encode_rejects_bad_input():
    with pytest.raises(ValueError, match="T, 21, 3"):
        feat.encode(np.zeros((5, 20, 3)), FPS)
    with pytest.raises(ValueError, match="at least 2"):
        feat.encode(tpose()[None], FPS)
    with pytest.raises(ValueError, match="frame 0"):
        feat.encode(np.zeros((5, 21, 3)), FPS)


def test_bone_lengths_of_canonical_poses():
    rng = np.random.default_rng(5)
    expected = CANONICAL.bone_lengths()[1:]
    pos = smooth_random_motion(rng, n=10)
    # a random pose with canonical bone lengths: random bone directions, lengths from CANONICAL
    dirs = rng.normal(size=(10, 21, 3))
    dirs /= np.linalg.norm(dirs, axis=-1, keepdims=True)
    fk = np.zeros((10, 21, 3))
    for j in range(1, 21):
        fk[:, j] = fk[:, CANONICAL.parents[j]] + dirs[:, j] * CANONICAL.bone_lengths()[j]
    np.testing.assert_allclose(feat.bone_lengths(fk), np.broadcast_to(expected, (10, 20)), atol=1e-12)
    np.testing.assert_allclose(feat.bone_lengths(place(tpose(), np.full(3, 0.7), np.ones((3, 2)))),
                               np.broadcast_to(expected, (3, 20)), atol=1e-12)
    assert feat.bone_lengths(pos).shape == (10, 20)


def standing(n: int) -> np.ndarray:
    return place(tpose(), np.zeros(n), np.zeros((n, 2)))


def test_contacts_stand_then_lift():
    pos = standing(60)
    left = [feat.ANKLES[0], feat.TOES[0]]
    lift = np.clip(np.arange(60) - 29, 0, None) * 0.012  # from frame 30 the left foot rises 12 mm/frame
    pos[:, left, 1] += lift[:, None]
    c = feat.foot_contacts(pos, FPS)
    assert c.shape == (60, 4) and c.dtype == np.float32
    # left ankle/toe: 0.048 m above rest at frame 33 (contact), 0.060 at frame 34 (not)
    expected_left = (np.arange(60) <= 33).astype(np.float32)
    np.testing.assert_array_equal(c[:, 0], expected_left)
    np.testing.assert_array_equal(c[:, 1], expected_left)
    np.testing.assert_array_equal(c[:, 2:], 1.0)


def test_contacts_foot_that_slides_is_not_in_contact():
    pos = standing(100)
    right = [feat.ANKLES[1], feat.TOES[1]]
    pos[:, right, 0] += (np.clip(np.arange(100) - 50, 0, None) * 2.0 / FPS)[:, None]  # 2 m/s from frame 50
    c = feat.foot_contacts(pos, FPS)
    expected = (np.arange(100) <= 49).astype(np.float32)
    np.testing.assert_array_equal(c[:, 2], expected)
    np.testing.assert_array_equal(c[:, 3], expected)
    np.testing.assert_array_equal(c[:, :2], 1.0)
    # a slower slide (0.3 m/s) stays below the speed threshold
    slow = standing(100)
    slow[:, right, 0] += (np.arange(100) * 0.3 / FPS)[:, None]
    np.testing.assert_array_equal(feat.foot_contacts(slow, FPS), 1.0)


def test_contacts_use_rest_heights_per_joint_type():
    """A clip floating 0.3 m above y = 0 still has its planted feet in contact (rest heights are
    estimated per clip); explicit rest heights at y = 0 put them out of contact."""
    pos = standing(30)
    pos[..., 1] += 0.3
    np.testing.assert_array_equal(feat.foot_contacts(pos, FPS), 1.0)
    np.testing.assert_array_equal(feat.foot_contacts(pos, FPS, rest_heights=(0.0, 0.0)), 0.0)
    ankle_rest = feat.estimate_floor(pos, feat.ANKLES)
    toe_rest = feat.estimate_floor(pos, feat.TOES)
    np.testing.assert_allclose([ankle_rest, toe_rest], [pos[0, 3, 1], pos[0, 4, 1]], atol=1e-12)


def test_skating_ratio_of_sliding_foot():
    n = 100
    pos = standing(n)
    left = [feat.ANKLES[0], feat.TOES[0]]
    right = [feat.ANKLES[1], feat.TOES[1]]
    pos[:, right, 1] += 0.3  # right foot in the air throughout
    # left foot on the floor, sliding at 1 m/s during steps 40..69 (30 of the 99 steps)
    pos[:, left, 0] += (np.clip(np.arange(n) - 40, 0, 30) * 1.0 / FPS)[:, None]
    for foot in ("both", "toe", "ankle"):
        ratio, speed = feat.skating(pos, FPS, foot=foot)
        assert abs(ratio - 0.30) <= 1.0 / (n - 1)
        assert ratio == pytest.approx(30 / 99)
        assert speed == pytest.approx(30 * 1.0 / 99)  # contact in all 99 steps, sliding 1 m/s in 30
    # lifting the foot while it slides removes the skating
    lifted = pos.copy()
    lifted[40:71, left, 1] += 0.1
    assert feat.skating(lifted, FPS) == (0.0, 0.0)
    # "both": a foot whose heel is up (only the toe low) is not in contact; "toe" still counts it
    heel_up = pos.copy()
    heel_up[40:71, feat.ANKLES[0], 1] += 0.1
    assert feat.skating(heel_up, FPS, foot="both")[0] == 0.0
    assert feat.skating(heel_up, FPS)[0] == pytest.approx(30 / 99)


def test_skating_needs_contact_in_both_frames():
    pos = standing(4)
    left = [feat.ANKLES[0], feat.TOES[0]]
    right = [feat.ANKLES[1], feat.TOES[1]]
    pos[:, right, 1] += 1.0
    pos[2:, left, 1] += 0.2  # lifted from frame 2: step 0->1 in contact, 1->2 and 2->3 not
    pos[:, left, 0] += (np.arange(4) * 1.0 / FPS)[:, None]
    for foot in ("toe", "both"):
        rest = {"floor": pos[0, left[1], 1], "ankle_floor": pos[0, left[0], 1]}
        ratio, speed = feat.skating(pos, FPS, foot=foot, **rest)
        assert ratio == pytest.approx(1 / 3)
        assert speed == pytest.approx(1.0)
    assert np.isnan(feat.skating(pos + [0, 1, 0], FPS, floor=0.0)[1])  # never in contact
    with pytest.raises(ValueError, match="foot must be"):
        feat.skating(pos, FPS, foot="heel")


# ---------------------------------------------------------------- torch twins


def test_decode_torch_matches_decode():
    rng = np.random.default_rng(6)
    pos = [smooth_random_motion(rng, n=120, speed=3.0) for _ in range(3)]
    f = np.stack([feat.encode(p, FPS) for p in pos])
    out = ft.decode_torch(torch.from_numpy(f), FPS).numpy()
    assert out.shape == (3, 120, 21, 3)
    assert np.abs(out - feat.decode(f, FPS)).max() < 1e-6
    starts = np.stack([feat.root_start(p, FPS) for p in pos])
    out = ft.decode_torch(torch.from_numpy(f), FPS, start=torch.from_numpy(starts)).numpy()
    assert np.abs(out - np.stack(pos)).max() < 1e-9
    # random (not encoded) features decode the same too
    g = rng.normal(size=(2, 50, 66))
    assert np.abs(ft.decode_torch(torch.from_numpy(g), FPS).numpy() - feat.decode(g, FPS)).max() < 1e-9


def test_root_trajectory_torch_and_velocities():
    pos, heading = constructed_walk()
    f = torch.from_numpy(feat.encode(pos, FPS))[None]
    traj = ft.root_trajectory_torch(f, FPS)
    assert traj.shape == (1, len(pos), 2)
    np.testing.assert_allclose(traj[0].numpy(), pos[:, 0, [0, 2]] - pos[0, 0, [0, 2]], atol=1e-9)
    traj3 = ft.root_trajectory_torch(f, FPS, with_heading=True)
    np.testing.assert_allclose(traj3[0].numpy(), feat.root_trajectory(f[0].numpy(), FPS), atol=1e-12)
    np.testing.assert_allclose(np.cos(traj3[0, :, 2].numpy()), np.cos(feat.headings(pos, FPS)), atol=1e-9)
    vel = ft.joint_velocities_torch(f, FPS)
    assert vel.shape == (1, len(pos) - 1, 21, 3)
    local = feat.encode(pos, FPS)[:, :63].reshape(-1, 21, 3)
    np.testing.assert_allclose(vel[0].numpy(), np.diff(local, axis=0) * FPS, atol=1e-9)
    np.testing.assert_allclose(vel[0, :100].numpy(), 0.0, atol=1e-9)  # a rigid T-pose walking straight


def test_bone_lengths_torch_and_gradients():
    pos = smooth_random_motion(np.random.default_rng(7), n=30)
    f = torch.from_numpy(feat.encode(pos, FPS)).float()[None].repeat(2, 1, 1).requires_grad_(True)
    bones = ft.bone_lengths_torch(f)
    assert bones.shape == (2, 30, 20)
    np.testing.assert_allclose(bones[0].detach().numpy(), feat.bone_lengths(pos), atol=1e-5)
    loss = bones.sum() + ft.decode_torch(f, FPS).square().sum() + ft.root_trajectory_torch(f, FPS).sum()
    loss.backward()
    assert torch.isfinite(f.grad).all() and f.grad.abs().sum() > 0
    # coincident joints (a collapsed pose) still give finite gradients
    z = torch.zeros(1, 5, 66, requires_grad=True)
    ft.bone_lengths_torch(z).sum().backward()
    assert torch.isfinite(z.grad).all()
    with pytest.raises(ValueError, match="B, T, 66"):
        ft.decode_torch(torch.zeros(5, 66), FPS)


# ---------------------------------------------------------------- real mocap


@pytest.mark.shared
def test_real_clips_round_trip(shared_mocap):
    bvh = pytest.importorskip("reslgan.mocap.bvh")
    retarget = pytest.importorskip("reslgan.mocap.retarget")
    paths = [shared_mocap / "cmu/mb2010/12_01.bvh"]
    paths += sorted((shared_mocap / "styled/bandai2").glob("*walk_normal*.bvh"))[:2]
    paths += sorted((shared_mocap / "styled/bandai1").glob("*run_*.bvh"))[:1]
    assert len(paths) == 4
    for path in paths:
        r = retarget.retarget(bvh.read(path))
        pos, fps = r.positions, r.fps
        f = feat.encode(pos, fps)
        start = feat.root_start(pos, fps)
        assert np.abs(feat.decode(f, fps, start) - pos).max() < 1e-9, path
        assert np.abs(feat.decode(f.astype(np.float32), fps, start) - pos).max() < 1e-3, path
        np.testing.assert_allclose(feat.bone_lengths(pos), np.broadcast_to(CANONICAL.bone_lengths()[1:],
                                   (len(pos), 20)), atol=1e-6, err_msg=str(path))
        c = feat.foot_contacts(pos, fps)
        assert 0.1 < c[:, [1, 3]].mean() < 0.8, (path, c.mean(axis=0))
        ratio, slide = feat.skating(pos, fps)  # clean capture: "toe" 0.17-0.30 at the 5 cm default
        assert ratio < 0.4 and slide < 0.8, (path, ratio, slide)
        ratio, slide = feat.skating(pos, fps, foot="both")  # 0.06-0.25
        assert ratio < 0.35 and slide < 0.7, (path, ratio, slide)
        assert feat.skating(pos, fps, height_m=0.03, foot="both")[0] < 0.15, path
        if "walk" in path.name or path.name == "12_01.bvh":
            assert 0.8 < np.median(f[:, 64]) < 1.8, (path, np.median(f[:, 64]))  # measured 0.87, 1.08, 1.00
            assert np.abs(np.median(f[:, 65])) < 0.2, path
            assert 0.4 < c[:, [1, 3]].mean() < 0.75, (path, c.mean(axis=0))  # measured 0.57-0.59
