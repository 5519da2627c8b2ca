"""Evaluation metrics on constructed motions whose answers are known in closed form."""

from __future__ import annotations

import numpy as np
import pytest

from reslgan.data import features
from reslgan.evaluate import metrics
from reslgan.mocap.kinematics import forward_kinematics, motion_positions, positions_to_motion
from reslgan.mocap.skeleton import CANONICAL

FPS = 60.0


def rest_pose() -> np.ndarray:
    """Canonical T-pose joint positions (21, 3) with the hips at their rest height above y = 0."""
    quats = np.zeros((1, 21, 4))
    quats[..., 3] = 1.0
    trans = np.broadcast_to(CANONICAL.offsets, (1, 21, 3)).copy()
    trans[0, 0] = 0.0
    pos = forward_kinematics(CANONICAL, quats, trans)[0][0]
    pos[:, 1] -= pos[:, 1].min()
    return pos


def walking(n: int = 600, speed: float = 1.2, turn: float = 0.3, swing: float = 0.1) -> np.ndarray:
    """A T-pose gliding along a circular arc (speed m/s, turning rad/s) with swinging arms: (n, 21, 3)."""
    t = np.arange(n) / FPS
    heading = turn * t
    pose = np.broadcast_to(rest_pose(), (n, 21, 3)).copy()
    for j in (15, 19):  # hands swing forward/back
        pose[:, j, 2] += swing * np.sin(2 * np.pi * 1.0 * t)
    c, s = np.cos(heading), np.sin(heading)
    x = pose[..., 0] * c[:, None] + pose[..., 2] * s[:, None]
    z = pose[..., 2] * c[:, None] - pose[..., 0] * s[:, None]
    root_x = np.concatenate([[0.0], np.cumsum(speed * np.sin(heading[:-1]) / FPS)])
    root_z = np.concatenate([[0.0], np.cumsum(speed * np.cos(heading[:-1]) / FPS)])
    return np.stack([x + root_x[:, None], pose[..., 1], z + root_z[:, None]], axis=-1)


def test_identity_has_zero_content_error() -> None:
    p = walking()
    errs = metrics.content_errors(p, p, FPS)
    assert set(errs) == {"traj_err_m", "traj_end_err_m", "turn_vel_err", "fwd_vel_err", "side_vel_err",
                         "joint_vel_err"}  # fmt: skip
    assert all(v == 0.0 for v in errs.values())


def test_forward_speed_offset_gives_known_errors() -> None:
    """+0.1 m/s forward on a straight walk: velocity error 0.1 and a path drifting 0.1 m per second."""
    f = features.encode(walking(turn=0.0), FPS)
    g = f.copy()
    g[:, features.FORWARD] += 0.1
    vel = metrics.root_velocity_error(f, g)
    assert vel["forward"] == pytest.approx(0.1)
    assert vel["turning"] == pytest.approx(0.0, abs=1e-12) and vel["sideways"] == pytest.approx(0.0, abs=1e-12)
    a, b = features.decode(f, FPS), features.decode(g, FPS)
    # Per 4-s window (240 frames) the gap at frame k is 0.1 k / fps: mean 0.1 * 119.5 / 60, end 0.1 * 239 / 60.
    mean_gap, end_gap = metrics.trajectory_errors(a, b, FPS)
    assert mean_gap == pytest.approx(0.1 * 119.5 / FPS, rel=1e-6)
    assert end_gap == pytest.approx(0.1 * 239 / FPS, rel=1e-6)
    assert metrics.content_errors(a, b, FPS)["traj_end_err_m"] == pytest.approx(end_gap)
    assert metrics.joint_velocity_error(f, g, FPS) == pytest.approx(0.0, abs=1e-12)
    # A clip shorter than one window is one window; a constant offset of the whole path is no error.
    assert metrics.trajectory_errors(a[:100], b[:100], FPS)[1] == pytest.approx(0.1 * 99 / FPS, rel=1e-6)
    assert metrics.trajectory_errors(a, a + [0.3, 0.0, -0.2], FPS) == pytest.approx((0.0, 0.0), abs=1e-12)


def test_jitter_of_a_sine_and_of_noise() -> None:
    """A 2 Hz sine of amplitude A: the second difference is A 2 (1 - cos(w dt)) / dt^2 |sin| (~A w^2), mean 2/pi."""
    n, amp, f_hz = 600, 0.05, 2.0
    t = np.arange(n) / FPS
    pos = np.zeros((n, 21, 3))
    pos[:, :, 0] = amp * np.sin(2 * np.pi * f_hz * t)[:, None]
    expected = amp * 2 * (1 - np.cos(2 * np.pi * f_hz / FPS)) * FPS**2 * 2 / np.pi
    assert metrics.jitter(pos, FPS) == pytest.approx(expected, rel=2e-3)
    assert metrics.jitter(pos + [1.0, 2.0, 3.0], FPS) == pytest.approx(expected, rel=2e-3)  # translation-free
    noisy = pos + np.random.default_rng(0).normal(0.0, 0.001, pos.shape)  # 1 mm of frame noise adds ~7 m/s^2
    assert metrics.jitter(noisy, FPS) > expected + 5.0


def test_joint_velocity_error_of_a_shifted_sine() -> None:
    f = features.encode(walking(), FPS)
    g = f.copy()
    t = np.arange(len(f)) / FPS
    g[:, 15 * 3] += 0.01 * np.sin(2 * np.pi * t)  # LeftHand local x, velocity amplitude 0.02 pi m/s
    expected = np.abs(np.diff(0.01 * np.sin(2 * np.pi * t)) * FPS).sum() / (len(f) - 1) / 21
    assert metrics.joint_velocity_error(f, g, FPS) == pytest.approx(expected, rel=1e-9)


def test_mismatched_shapes_are_an_error() -> None:
    p = walking()
    with pytest.raises(ValueError, match="same shape"):
        metrics.content_errors(p, p[:-1], FPS)


def test_sliding_foot_has_known_skating_ratio_and_speed() -> None:
    """Left toe on the floor: sliding at 1 m/s for the first half of the steps, still for the rest."""
    n = 121
    pos = np.broadcast_to(rest_pose(), (n, 21, 3)).copy()
    pos[:, 4, 1] = 0.02  # left toe on the floor
    pos[:, 8, 1] = 0.30  # right toe in the air the whole time
    steps = np.where(np.arange(n - 1) < 60, 1.0 / FPS, 0.0)
    pos[:, 4, 0] = np.concatenate([[0.0], np.cumsum(steps)])
    ratio, speed = metrics.skating(pos, FPS)
    assert ratio == pytest.approx(0.5)
    assert speed == pytest.approx(0.5)
    pos[:, 4, 1] = 0.30  # both feet lifted above a given floor: no contact at all
    ratio, speed = metrics.skating(pos, FPS, floor=0.0)
    assert ratio == 0.0 and np.isnan(speed)


def test_sine_joint_spectrum_peaks_at_its_frequency() -> None:
    n, f_hz, amp = 480, 2.0, 0.2
    feats = features.encode(walking(n), FPS)
    feats[:, :63] = np.tile(rest_pose().reshape(-1), (n, 1))
    hand = CANONICAL.index("LeftHand")
    feats[:, hand * 3] += amp * np.sin(2 * np.pi * f_hz * np.arange(n) / FPS)
    joints = metrics.key_joints("tired")
    spec = metrics.joint_spectrum(feats, FPS, joints)
    grid = metrics.frequency_grid()
    col = joints.index(hand)
    assert grid[spec[:, col].argmax()] == pytest.approx(f_hz)
    assert spec[:, col].max() == pytest.approx(amp / 2 / 3, rel=1e-6)  # A/2 on x, averaged over x, y, z
    others = [k for k in range(len(joints)) if k != col]
    assert np.abs(spec[:, others]).max() < 1e-12
    # Same motion at another length: the same spectrum on the common grid, so the distance is ~0.
    spec_short = metrics.joint_spectrum(feats[:240], FPS, joints)
    assert metrics.spectral_distance(spec, spec_short) < 1e-3
    assert metrics.spectral_distance(spec, np.zeros_like(spec)) == pytest.approx(np.abs(spec).mean())


def test_key_joints_from_paper_and_config() -> None:
    names = [CANONICAL.names[j] for j in metrics.key_joints("zombie")]
    assert names == ["LeftForeArm", "RightForeArm", "LeftHand", "RightHand"]
    assert [CANONICAL.names[j] for j in metrics.key_joints("proud")] == list(metrics.DEFAULT_KEY_JOINTS)
    table = {"proud": ["Head", "Neck1"]}
    assert metrics.key_joints("proud", table) == (CANONICAL.index("Head"), CANONICAL.index("Neck1"))


def test_frechet_distance_known_values() -> None:
    rng = np.random.default_rng(0)
    a = rng.normal(size=(20000, 4))
    assert metrics.frechet_distance(a, a) == pytest.approx(0.0, abs=1e-6)
    shift = np.array([1.0, 2.0, 0.0, -0.5])
    b = rng.normal(size=(20000, 4)) + shift
    assert metrics.frechet_distance(a, b) == pytest.approx(float(shift @ shift), abs=0.05)
    # Fewer samples than dimensions: singular covariances still give a finite, non-negative number.
    few = rng.normal(size=(3, 16))
    value = metrics.frechet_distance(few, few + 1.0)
    assert np.isfinite(value) and value == pytest.approx(16.0, rel=0.05)
    assert np.isnan(metrics.frechet_distance(a[:1], b))


def test_bone_length_error_raw_and_after_export() -> None:
    pos = walking(120, swing=0.0)
    assert metrics.bone_length_error(pos) == pytest.approx((0.0, 0.0), abs=1e-12)
    stretched = pos.copy()
    stretched[:, 15:17] += (pos[:, 15:16] - pos[:, 14:15]) * 0.1  # hand and finger moved out: forearm 10 % longer
    forearm = CANONICAL.bone_lengths()[15]
    worst, mean = metrics.bone_length_error(stretched)
    assert worst == pytest.approx(0.1 * forearm, rel=1e-9)
    assert mean == pytest.approx(0.1 * forearm / 20, rel=1e-9)
    exported = motion_positions(positions_to_motion(stretched, FPS))
    assert metrics.bone_length_error(exported)[0] <= 1e-6


# ------------------------------------------------------------------ turns: lean into the curve, heading, actions


def _leaning(turn: float, lean_deg: float, yaw_deg: float = 0.0, n: int = 240) -> np.ndarray:
    """``walking`` on an arc turning ``turn`` rad/s, its body above the hips tilted ``lean_deg`` to its left and the
    whole body turned ``yaw_deg`` (to the left) about the hips."""
    from reslgan.data.features import rotate_y

    pos = walking(n, turn=turn, swing=0.0)
    heading = turn * np.arange(n) / FPS
    hips = pos[:, :1]
    local = rotate_y(pos - hips, -heading[:, None])  # facing +Z: x is the character's left
    above = local[:, 9:]
    tilt = np.radians(lean_deg)
    above[..., 0], above[..., 1] = (above[..., 0] * np.cos(tilt) + above[..., 1] * np.sin(tilt),
                                    above[..., 1] * np.cos(tilt) - above[..., 0] * np.sin(tilt))  # fmt: skip
    local[:, 9:] = above
    local = rotate_y(local, np.full((n, 1), np.radians(yaw_deg)))
    return rotate_y(local, heading[:, None]) + hips


def test_lean_into_the_curve_and_heading_against_the_inputs() -> None:
    from reslgan.evaluate import turns

    left = _leaning(0.8, 3.0)  # a left turn (46 deg/s) leaning 3 degrees into it
    np.testing.assert_allclose(turns.lateral_lean_deg(left, FPS), 3.0, atol=1e-3)  # the facing smoothing's edges
    np.testing.assert_allclose(turns.turning_rate_deg_s(left, FPS)[80:-80], np.degrees(0.8), atol=0.01)  # off the edges
    same = turns.turn_figures(left, left, FPS)
    assert same["lean_in_deg"] == pytest.approx(3.0, abs=1e-3)
    assert same["lean_out_deg"] == pytest.approx(3.0, abs=1e-3)
    assert same["heading_err_deg"] == pytest.approx(0.0, abs=1e-9)
    # the same turn leaning out of the curve, and one whose body faces 10 degrees further left than its path
    out = turns.turn_figures(left, _leaning(0.8, -3.0), FPS)
    assert out["lean_in_deg"] == pytest.approx(3.0, abs=1e-3) and out["lean_out_deg"] == pytest.approx(-3.0, abs=1e-3)
    turned = turns.turn_figures(left, _leaning(0.8, 3.0, yaw_deg=10.0), FPS)
    assert turned["heading_err_deg"] == pytest.approx(10.0, abs=1e-3)
    # a right turn leaning right leans into its curve too; a straight walk has no curve to lean into
    right = _leaning(-0.8, -3.0)
    assert turns.turn_figures(right, right, FPS)["lean_in_deg"] == pytest.approx(3.0, abs=1e-3)
    straight = turns.turn_figures(_leaning(0.0, 3.0), _leaning(0.0, 3.0), FPS)
    assert np.isnan(straight["lean_in_deg"]) and np.isnan(straight["lean_out_deg"])
    tr = turns.trace(left, _leaning(0.8, 3.0, yaw_deg=10.0), FPS)
    assert np.all(tr.turning == 1.0)
    np.testing.assert_allclose(tr.heading_out - tr.heading_in, 10.0, atol=1e-3)
    with pytest.raises(ValueError, match="same shape"):
        turns.trace(left, left[:-1], FPS)


def test_windows_are_labelled_by_what_their_root_does() -> None:
    from reslgan.evaluate.actions import window_actions, window_turns_deg

    w = np.zeros((6, 61, 66))
    for k, deg in enumerate((45.0, -45.0, 5.0, 20.0, 45.0, -90.0)):
        w[k, :, 63] = np.radians(deg)  # rad/s over 60 moving frames at 60 fps: ``deg`` degrees in the window
    np.testing.assert_allclose(window_turns_deg(w, FPS), [45.0, -45.0, 5.0, 20.0, 45.0, -90.0])
    labels = window_actions(["turn", "turn", "turn", "turn", "walk", "run"], w, FPS)
    assert labels.tolist() == ["turn-left", "turn-right", "walk", "", "turn-left", "run"]
    with pytest.raises(ValueError, match="2 clip actions for 6 windows"):
        window_actions(["turn", "walk"], w, FPS)


def test_a_chest_twisted_against_the_pelvis_is_off_the_inputs_heading() -> None:
    """Shoulders turned 10 degrees left and hips 10 degrees right barely move the body's mean facing (the shoulders
    are wider, so by 3 degrees); the heading error, taken for the pelvis and the chest each on its own, sees both
    10-degree twists."""
    from reslgan.data.features import rotate_y
    from reslgan.evaluate import turns

    left = _leaning(0.8, 0.0)
    heading = 0.8 * np.arange(len(left)) / FPS
    hips = left[:, :1]
    local = rotate_y(left - hips, -heading[:, None])
    local[:, 9:] = rotate_y(local[:, 9:], np.full((len(left), 1), np.radians(10.0)))  # the trunk, head and arms
    local[:, 1:9] = rotate_y(local[:, 1:9], np.full((len(left), 1), np.radians(-10.0)))  # the legs
    twisted = rotate_y(local, heading[:, None]) + hips
    assert np.degrees(np.abs(turns.headings(twisted, FPS) - turns.headings(left, FPS))).max() < 4.0
    assert turns.turn_figures(left, twisted, FPS)["heading_err_deg"] == pytest.approx(10.0, abs=1e-3)


def test_the_turn_figure_draws_lean_and_heading(tmp_path) -> None:
    from matplotlib.image import imread

    from reslgan.evaluate import figures, turns

    left = _leaning(0.8, 3.0)
    traces = {"out": turns.trace(left, _leaning(0.8, -3.0), FPS), "same": turns.trace(left, left, FPS)}
    path = figures.turn_trace(tmp_path / "turn.png", FPS, traces, "a left turn")
    image = imread(path)
    assert image.shape[:2] == (460, 1100)  # 11 x 4.6 inches at 100 dpi
    assert image[..., :3].std() > 0.05  # drawn, not blank
