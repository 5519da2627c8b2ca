"""Per-frame motion features: root-relative, facing-aligned joint positions plus root velocities.

Why this layout: the network should see poses independent of where the character stands and which
way it faces, while the root's motion stays recoverable by integration. Each frame is 66 values:

* ``[0:63]`` the 21 canonical joints' (x, y, z) relative to the root (the floor projection of Hips),
  rotated by ``-heading`` so the character faces +Z; y is the absolute height (untouched).
* ``[63]`` turning velocity (rad/s): ``wrap(heading[t+1] - heading[t]) * fps``.
* ``[64]`` forward and ``[65]`` sideways root velocity (m/s): ``root[t+1] - root[t]`` expressed in
  frame t's local frame (forward = local +Z, sideways = local +X, the character's left) times fps.

The last frame has no successor: its velocities repeat frame T-2's so every frame is defined, and
``decode`` ignores them (they would only move a frame T that does not exist).

Heading is the angle about +Y that turns +Z into the facing direction, so facing = (sin h, 0, cos h).
The facing direction is the average of the hip and shoulder across-vectors (left minus right,
which is +X in the canonical T-pose) crossed with up, projected on the floor and Gaussian-smoothed
over time (sigma in seconds, so the smoothing is the same at any frame rate).

Every function is numpy only (the stylize path runs without scipy), and works per frame too: the streamer
calls ``raw_facing``, ``pose_features``, ``root_velocity``, ``place`` and ``root_step`` on one frame at a
time, so offline and streaming share one encode and one decode.

Yaw rotations are written out as cos/sin (they are planar) so the torch twin in
``features_torch`` is the same arithmetic; tests check them against ``scipy.spatial.transform``.

Float32 drift: ``decode`` integrates in float64 whatever the input dtype, so casting features to
float32 only adds their rounding: measured max error 0.6-1.3e-7 m over 4-6 s clips (walks, 3 m/s
runs turning at up to 9 rad/s) and 2.2e-7 m over 20 s / 70 m; tests bound it at 1 mm (and 1e-5 m).
A float64 round trip is exact to ~1e-14 m.
"""

from __future__ import annotations

import numpy as np

from reslgan.data.filters import gaussian_taps, scipy_radius, smooth
from reslgan.mocap.rotations import rotate_about
from reslgan.mocap.skeleton import CANONICAL, CANONICAL_NAMES

N_JOINTS = len(CANONICAL_NAMES)
N_POSE = 3 * N_JOINTS
N_FEATURES = N_POSE + 3
#: Columns of one feature frame: the local pose, then the three root velocities.
POSITIONS = slice(0, N_POSE)
ROOT = slice(N_POSE, N_FEATURES)
TURN = N_POSE
FORWARD = TURN + 1
SIDEWAYS = TURN + 2

#: Default facing smoothing: 4 frames at 60 fps.
FACING_SIGMA_S = 4.0 / 60.0

HIPS = CANONICAL.index("Hips")
#: The hips' local x and z feature channels: the hips' horizontal offset from the root, zero in every clip.
HIPS_HORIZONTAL = (3 * HIPS, 3 * HIPS + 2)
_LEFT_UP_LEG, _RIGHT_UP_LEG = CANONICAL.index("LeftUpLeg"), CANONICAL.index("RightUpLeg")
_LEFT_ARM, _RIGHT_ARM = CANONICAL.index("LeftArm"), CANONICAL.index("RightArm")
#: Ankle (Foot) and toe (ToeBase) joints, left then right; contact columns are (LA, LT, RA, RT).
ANKLES = (CANONICAL.index("LeftFoot"), CANONICAL.index("RightFoot"))
TOES = (CANONICAL.index("LeftToeBase"), CANONICAL.index("RightToeBase"))

#: Contact thresholds (see ``foot_contacts``): height above the joint's rest height, horizontal speed.
CONTACT_HEIGHT_M = 0.05
CONTACT_SPEED_MPS = 0.5
#: Percentile of a joint type's heights over a clip taken as its rest (planted) height.
FLOOR_PERCENTILE = 5.0


def _check_positions(positions: np.ndarray, min_frames: int = 1) -> np.ndarray:
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 3 or p.shape[1:] != (N_JOINTS, 3):
        raise ValueError(f"positions must be (T, {N_JOINTS}, 3), got {p.shape}")
    if p.shape[0] < min_frames:
        raise ValueError(f"need at least {min_frames} frames, got {p.shape[0]}")
    if not np.isfinite(p).all():
        raise ValueError("positions contain NaN or infinite values")
    return p


def _check_fps(fps: float) -> float:
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    return float(fps)


def rotate_y(vectors: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotate (..., 3) vectors about +Y by ``angle`` (radians, broadcast over the leading axes)."""
    return rotate_about(vectors, angle, "Y")


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def raw_facing(positions: np.ndarray) -> np.ndarray:
    """Unit facing directions (..., 3) on the floor of world positions (..., 21, 3), before smoothing: the
    average of the hip and shoulder across-vectors crossed with up. ValueError naming the frame if undefined."""
    p = np.asarray(positions, dtype=np.float64)
    hips = p[..., _LEFT_UP_LEG, :] - p[..., _RIGHT_UP_LEG, :]
    across = 0.5 * (hips + (p[..., _LEFT_ARM, :] - p[..., _RIGHT_ARM, :]))
    # across x up = (-a_z, 0, a_x): already on the floor.
    facing = np.zeros(across.shape)
    facing[..., 0] = -across[..., 2]
    facing[..., 2] = across[..., 0]
    return _unit_rows(facing.reshape(-1, 3), "raw facing").reshape(facing.shape)


def facing_taps(fps: float, facing_sigma_s: float = FACING_SIGMA_S) -> np.ndarray:
    """The facing smoothing's taps at ``fps`` (``scipy.ndimage.gaussian_filter1d``'s kernel, 4 sigma)."""
    sigma = facing_sigma_s * _check_fps(fps)
    return gaussian_taps(sigma, scipy_radius(sigma)) if sigma > 0 else np.ones(1)


def facing_directions(positions: np.ndarray, fps: float,
                      facing_sigma_s: float = FACING_SIGMA_S) -> np.ndarray:
    """Smoothed unit facing directions (T, 3) on the floor (y = 0), from world positions (T, 21, 3).

    Each frame's direction is normalised before smoothing so every frame weighs the same; raises
    ValueError naming the frame if the facing is undefined (across-vectors vertical or cancelling).
    """
    p = _check_positions(positions)
    facing = raw_facing(p)
    taps = facing_taps(fps, facing_sigma_s)
    if len(taps) > 1:
        facing = _unit_rows(smooth(facing, taps, axis=0), "smoothed facing")
    return facing


def _unit_rows(v: np.ndarray, what: str) -> np.ndarray:
    norm = np.sqrt(np.add.reduce(v * v, axis=-1))
    if norm.min() < 1e-9:
        bad = np.flatnonzero(norm < 1e-9)
        raise ValueError(f"{what} direction undefined at frame {int(bad[0])} ({bad.size} frames)")
    return v / norm[:, None]


def headings(positions: np.ndarray, fps: float, facing_sigma_s: float = FACING_SIGMA_S) -> np.ndarray:
    """Heading per frame (T,) in [-pi, pi]: the angle about +Y turning +Z into the facing direction."""
    f = facing_directions(positions, fps, facing_sigma_s)
    return np.arctan2(f[:, 0], f[:, 2])


def root_positions(positions: np.ndarray) -> np.ndarray:
    """The root: floor projection of Hips, (T, 3) with y = 0."""
    p = np.asarray(positions, dtype=np.float64)
    root = p[:, HIPS].copy()
    root[:, 1] = 0.0
    return root


def pose_features(positions: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """The local pose (..., 63) of world positions (..., 21, 3): root-relative, rotated by ``-heading``."""
    p = np.asarray(positions, dtype=np.float64)
    root = p[..., HIPS : HIPS + 1, :] * np.array([1.0, 0.0, 1.0])
    local = rotate_y(p - root, -np.asarray(heading, dtype=np.float64)[..., None])
    return local.reshape(*p.shape[:-2], N_POSE)


def root_velocity(hips: np.ndarray, hips_next: np.ndarray, heading: np.ndarray, heading_next: np.ndarray,
                  fps: float) -> np.ndarray:
    """``[turn, forward, sideways]`` (..., 3) from Hips (..., 3) of a frame and the next, and their headings."""
    step = rotate_y((np.asarray(hips_next) - np.asarray(hips)) * np.array([1.0, 0.0, 1.0]), -np.asarray(heading))
    out = np.empty(step.shape)
    out[..., 0] = wrap_angle(np.asarray(heading_next) - np.asarray(heading))
    out[..., 1], out[..., 2] = step[..., 2], step[..., 0]
    out *= fps
    return out


def encode(positions: np.ndarray, fps: float, facing_sigma_s: float = FACING_SIGMA_S) -> np.ndarray:
    """Features (T, 66) float64 from canonical world positions (T, 21, 3) in metres, Y up (T >= 2)."""
    p = _check_positions(positions, min_frames=2)
    fps = _check_fps(fps)
    heading = headings(p, fps, facing_sigma_s)
    out = np.empty((len(p), N_FEATURES))
    out[:, POSITIONS] = pose_features(p, heading)
    out[:-1, ROOT] = root_velocity(p[:-1, HIPS], p[1:, HIPS], heading[:-1], heading[1:], fps)
    out[-1, ROOT] = out[-2, ROOT]
    return out


def root_start(positions: np.ndarray, fps: float, facing_sigma_s: float = FACING_SIGMA_S) -> np.ndarray:
    """``[x, z, heading]`` of frame 0 (same smoothing as ``encode``): what ``decode`` needs to put
    the clip back where it was."""
    p = _check_positions(positions)
    heading = headings(p, fps, facing_sigma_s)
    return np.array([p[0, HIPS, 0], p[0, HIPS, 2], heading[0]])


def root_step(features: np.ndarray, heading: np.ndarray, fps: float) -> np.ndarray:
    """World root displacement ``[dx, dz]`` (..., 2) over one frame step of feature frames (..., 66) at
    ``heading`` (...): the local forward/sideways velocity turned to the world, over ``fps``."""
    f = np.asarray(features, dtype=np.float64)
    local = np.zeros((*f.shape[:-1], 3))
    local[..., 0], local[..., 2] = f[..., SIDEWAYS], f[..., FORWARD]
    return rotate_y(local, np.asarray(heading))[..., ::2] / fps


def root_trajectory(features: np.ndarray, fps: float, start: np.ndarray | None = None) -> np.ndarray:
    """Integrated root ``[x, z, heading]`` per frame, (..., T, 3), from features (..., T, 66).

    heading[0] and (x, z)[0] come from ``start`` (..., 3) (default origin, heading 0); the heading
    is unwrapped (a running sum). The last frame's velocities are not used.
    """
    f = np.asarray(features, dtype=np.float64)
    if f.ndim < 2 or f.shape[-1] != N_FEATURES:
        raise ValueError(f"features must be (..., T, {N_FEATURES}), got {f.shape}")
    fps = _check_fps(fps)
    lead = f.shape[:-2]
    s = np.zeros((*lead, 3)) if start is None else np.broadcast_to(np.asarray(start, np.float64), (*lead, 3))
    zero = np.zeros((*lead, 1))
    heading = s[..., 2:3] + np.concatenate([zero, np.cumsum(f[..., :-1, TURN], axis=-1)], axis=-1) / fps
    step = root_step(f[..., :-1, :], heading[..., :-1], fps)
    x = s[..., 0:1] + np.concatenate([zero, np.cumsum(step[..., 0], axis=-1)], axis=-1)
    z = s[..., 1:2] + np.concatenate([zero, np.cumsum(step[..., 1], axis=-1)], axis=-1)
    return np.stack([x, z, heading], axis=-1)


def place(features: np.ndarray, x: np.ndarray, z: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """World positions (..., 21, 3) of feature frames (..., 66) whose root is at (x, z) facing ``heading``."""
    f = np.asarray(features, dtype=np.float64)
    local = f[..., POSITIONS].reshape(*f.shape[:-1], N_JOINTS, 3)
    world = rotate_y(local, np.asarray(heading)[..., None])
    world[..., 0] += np.asarray(x)[..., None]
    world[..., 2] += np.asarray(z)[..., None]
    return world


def decode(features: np.ndarray, fps: float, start: np.ndarray | None = None) -> np.ndarray:
    """World positions (..., T, 21, 3) from features (..., T, 66); inverse of ``encode`` given
    ``start = root_start(positions)`` (else the clip starts at the origin facing +Z)."""
    traj = root_trajectory(features, fps, start)
    return place(features, traj[..., 0], traj[..., 1], traj[..., 2])


def bone_lengths(positions: np.ndarray) -> np.ndarray:
    """Lengths (..., 20) of the canonical bones (joints 1..20 to their parents) from (..., 21, 3)."""
    p = np.asarray(positions, dtype=np.float64)
    if p.shape[-2:] != (N_JOINTS, 3):
        raise ValueError(f"positions must be (..., {N_JOINTS}, 3), got {p.shape}")
    return np.linalg.norm(p[..., 1:, :] - p[..., CANONICAL.parents[1:], :], axis=-1)


def estimate_floor(positions: np.ndarray, joints: tuple[int, ...] = TOES,
                   percentile: float = FLOOR_PERCENTILE) -> float:
    """Rest height of a joint type: a low percentile of its heights over the clip (joints pooled).

    Why: the floor is y = 0 only approximately (marker offsets, retargeting, a skeleton whose
    toe joint sits above the sole), and the ankle's planted height depends on the source foot's
    pitch. A low percentile of the joint's own heights is where it rests when planted.
    """
    p = np.asarray(positions, dtype=np.float64)
    return float(np.percentile(p[:, list(joints), 1], percentile))


def clip_rest_heights(positions: np.ndarray) -> tuple[float, float]:
    """``(ankle, toe)`` rest heights of a clip (``estimate_floor`` of each joint type): the floor that
    ``foot_contacts`` measures contacts from, and the one the foot fix keeps planted feet on."""
    return estimate_floor(positions, ANKLES), estimate_floor(positions, TOES)


def _horizontal_speed_central(p: np.ndarray, fps: float) -> np.ndarray:
    """(T, K) horizontal speed of (T, K, 3) points, central differences (one-sided at the ends)."""
    if len(p) < 2:
        return np.zeros(p.shape[:2])
    return np.linalg.norm(np.gradient(p[..., [0, 2]], axis=0), axis=-1) * fps


def foot_contacts(positions: np.ndarray, fps: float, height_m: float = CONTACT_HEIGHT_M,
                  speed_mps: float = CONTACT_SPEED_MPS,
                  rest_heights: tuple[float, float] | None = None) -> np.ndarray:
    """Foot contacts (T, 4) float32 0/1 for LeftFoot, LeftToeBase, RightFoot, RightToeBase.

    A joint is in contact when its height above its joint type's rest height is below ``height_m``
    (default 0.05 m) AND its horizontal speed (central differences) is below ``speed_mps``
    (default 0.5 m/s). ``rest_heights = (ankle, toe)`` in metres; by default each is estimated per
    clip as the 5th percentile of that joint type's heights, left and right pooled.

    Why per joint type and per clip: on retargeted real clips the planted ankle sits 2.2 cm (Xia),
    4.8 cm (CMU 12_01) or 11.4 cm (Bandai) above y = 0 and the toe joint -0.6 to 4.3 cm (the
    source foot's pitch is kept), so no absolute threshold fits both joints and all sources.
    Relative to the rest heights, planted joints stay within 0-2 cm (90th percentile <= 3.5 cm)
    and the swing foot rises well above 5 cm; stance speeds are < 0.3 m/s, swing speeds 2-5 m/s.
    These defaults give one contact run per step and toe contact in ~57-61 % of walking frames,
    ~15-20 % of running frames.
    """
    p = _check_positions(positions)
    fps = _check_fps(fps)
    joints = [ANKLES[0], TOES[0], ANKLES[1], TOES[1]]
    ankle_rest, toe_rest = clip_rest_heights(p) if rest_heights is None else rest_heights
    rest = np.array([ankle_rest, toe_rest, ankle_rest, toe_rest])
    feet = p[:, joints]
    low = feet[..., 1] - rest < height_m
    slow = _horizontal_speed_central(feet, fps) < speed_mps
    return (low & slow).astype(np.float32)


def contacts_kept(reference: np.ndarray, output: np.ndarray, fps: float) -> float:
    """Share of the input's planted frames where the output's same foot is planted too (ankle or toe in contact,
    ``foot_contacts``, both clips measured from the input's floor: the output walks on the same floor).
    What skating cannot see: a foot that hovers where the input's stands. NaN when the input never plants a foot.
    """
    ref_p, out_p = _check_positions(reference), _check_positions(output)
    if ref_p.shape != out_p.shape:
        raise ValueError(f"the clips must have the same shape, got {ref_p.shape} and {out_p.shape}")
    rest = clip_rest_heights(ref_p)
    ref, out = (planted_feet(foot_contacts(p, fps, rest_heights=rest)) for p in (ref_p, out_p))
    return float((ref & out).sum() / ref.sum()) if ref.any() else float("nan")


def planted_feet(contacts: np.ndarray) -> np.ndarray:
    """(T, 2) bool, left and right: a foot is planted when its ankle or its toe is in contact (``foot_contacts``
    columns LeftFoot, LeftToeBase, RightFoot, RightToeBase)."""
    c = np.asarray(contacts) > 0.5
    return np.stack([c[:, 0] | c[:, 1], c[:, 2] | c[:, 3]], axis=1)


def skating(positions: np.ndarray, fps: float, height_m: float = 0.05, speed_mps: float = 0.5,
            floor: float | None = None, foot: str = "toe",
            ankle_floor: float | None = None) -> tuple[float, float]:
    """Foot skating, the evaluation definition: ``(ratio, mean_slide_speed)``.

    Over the T-1 frame steps t -> t+1, a foot is in contact when it is low (below ``height_m``
    above the floor) in both frames; it skates when in contact and its horizontal speed
    ``|xz[t+1] - xz[t]| * fps`` exceeds ``speed_mps``. ratio = share of steps where either foot
    skates; mean_slide_speed = mean horizontal speed (m/s) over all contact (foot, step) pairs (NaN
    when there is none).

    ``foot`` picks the joints: ``"toe"`` (default: LeftToeBase/RightToeBase, the ball of the foot,
    the last part to leave the floor), ``"ankle"`` (LeftFoot/RightFoot), or ``"both"``: the foot
    is low when its ankle AND its toe are low, and its speed is the slower of the two (the planted
    part). Heights are measured from ``floor`` for toes and ``ankle_floor`` for ankles, by default
    the clip's own rest heights (``estimate_floor``: 5th percentile of that joint type's heights).

    Baseline on clean capture (retargeted real clips at 60 fps; clean -> whole body slid 4 cm at
    3 Hz): "toe" 0.17-0.30 -> 0.37-0.73 (CMU 12_01 0.29), "both" 0.06-0.21 -> 0.26-0.63 (12_01
    0.11). It is not zero at 5 cm because a landing foot is within 5 cm of the floor for ~0.1 s
    while still moving at 2-4 m/s; ``height_m=0.03`` lowers it to 0.00-0.10 ("both") and
    0.01-0.13 ("toe") with the slid clips still at 0.20-0.60.
    """
    p = _check_positions(positions, min_frames=2)
    fps = _check_fps(fps)
    if foot not in ("toe", "ankle", "both"):
        raise ValueError(f"foot must be 'toe', 'ankle' or 'both', got {foot!r}")
    rest = np.array([
        estimate_floor(p, ANKLES) if ankle_floor is None else ankle_floor,
        estimate_floor(p, TOES) if floor is None else floor,
    ])
    # (T, 2 feet, 2 joints): ankle, toe
    joints = p[:, [[ANKLES[0], TOES[0]], [ANKLES[1], TOES[1]]]]
    low_joint = joints[..., 1] - rest < height_m
    speed_joint = np.linalg.norm(np.diff(joints[..., [0, 2]], axis=0), axis=-1) * fps
    pick = {"ankle": [0], "toe": [1], "both": [0, 1]}[foot]
    low = low_joint[..., pick].all(axis=-1)
    speed = speed_joint[..., pick].min(axis=-1)
    contact = low[:-1] & low[1:]
    skate = contact & (speed > speed_mps)
    ratio = float(skate.any(axis=1).mean())
    mean_speed = float(speed[contact].mean()) if contact.any() else float("nan")
    return ratio, mean_speed
