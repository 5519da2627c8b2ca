"""Procedural walk/run clips on the CMU 31-joint skeleton, so CI can run the real pipeline without mocap.

The clips look like Hahne's 2010 MotionBuilder-friendly CMU release (``cmu_mb2010_31j``): the same joint
names, hierarchy, rest offsets (subject 12's, CMU units), End Sites, channel layout (6 channels on
``Hips``, ``Zrotation Yrotation Xrotation`` elsewhere), 120 fps, and a synthetic T-pose as frame 0
(all zeros except the release's fixed pattern), so parsing, T-pose dropping and retargeting run on
them exactly as on real files.

How a clip is made (everything is a pure function of the seed):

* A ground path: speed and a smooth random turning-rate curve (per-clip speed factor 0.85-1.15, a
  constant curve bias plus three slow sines); cadence scales with speed**0.4, stride = speed / cadence.
* Footfalls: each foot is planted flat at a world point next to the path (stance lasts ``duty`` of
  a gait cycle), rolls about its planted toe joint in late stance (heel-off), and swings to the next
  plant along an eased, lifted arc. The legs are solved by two-bone IK from the hip joint to the
  ankle target, so planted ankles and toes do not slide; where a target is out of reach the ankle
  rises a little further (heel up behind, toe up in front).
* The root bobs twice per cycle (highest at mid-stance when walking, lowest when running), sways
  toward the stance foot, the pelvis rotates and rolls; spine, neck and head carry the style's lean
  and tilt; the arms swing opposite to the legs.
* Per clip, every style amplitude is scaled by its own factor in 0.9-1.1, and smooth noise (about
  0.6 degrees) moves the upper body. A clip's random draws depend only on the seed (and subject),
  so one seed with two styles starts at the same place with the same turning curve.

Measured differences (means over 12 clips of 6 s per style, seeds 0-11, from forward kinematics in
metres and degrees; ``lean`` is the angle of Hips->Neck1 from vertical, ``head`` the angle of Neck1->Head
from vertical, ``hand h`` hand minus hips height, ``hand fwd`` the hands' distance in front of the hips
along the walking direction, ``swing`` the peak-to-peak range of that distance, ``sway`` the lateral
hip oscillation amplitude, ``knee`` the largest knee flexion; ``tests/test_synthetic.py`` computes
them the same way and checks the differences):

======  =======  =====  =====  ====  ====  ======  ========  =====  =====  ====  ======  =====
action  style    speed  steps  lean  head  hand h  hand fwd  swing  sway   knee  flight  skate
                 m/s    /min   deg   deg   m       m         m      m      deg   share   ratio
======  =======  =====  =====  ====  ====  ======  ========  =====  =====  ====  ======  =====
walk    neutral  1.32   115    2.1   3.4   -0.14   0.07      0.40   0.023  69    0       0.09
walk    tired    0.86   96     21.1  33.5  -0.22   0.10      0.13   0.029  65    0       0.19
walk    zombie   0.59   82     5.2   12.7  +0.30   0.43      0.03   0.065  38    0       0.06
walk    old      0.81   100    8.9   3.4   -0.14   0.17      0.17   0.035  63    0       0.17
run     neutral  3.05   169    5.1   4.5   +0.02   0.18      0.31   0.017  118   0.35    0.01
run     tired    2.24   151    20.4  31.5  -0.14   0.22      0.20   0.017  99    0.26    0.02
run     zombie   1.63   133    6.7   12.5  +0.27   0.44      0.04   0.051  69    0.31    0.04
run     old      1.83   145    10.8  3.6   -0.04   0.24      0.19   0.017  87    0.20    0.03
======  =======  =====  =====  ====  ====  ======  ========  =====  =====  ====  ======  =====

``flight`` is the share of frames with neither foot's heel nor toe within 1.5 cm of the floor;
``skate`` is ``features.skating`` (toe) after retargeting at 60 fps (first 4 seeds), where the real
CMU walk 12_01 gives 0.29. 12_01 also has its hips at 0.90 m, hands 0.15 m below the hips, a lean of
3.3 degrees and the planted ankle and toe 5 and 3 cm above the floor; the synthetic clips are close.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.ndimage import gaussian_filter1d

from reslgan.mocap.motion import POSITION_CHANNELS, Motion
from reslgan.mocap.rotations import (
    IDENTITY,
    euler_to_quat,
    matrix_to_quat,
    quat_apply,
    quat_inverse,
    quat_multiply,
    quat_to_euler,
    rotate_about,
    two_vector_frame,
)
from reslgan.mocap.skeleton import CMU_UNIT_M, Skeleton

#: Family name the retargeter knows this skeleton by; the ``skeleton`` column of labels.tsv.
SKELETON_FAMILY = "cmu_mb2010_31j"
#: Capture rate of the CMU release (``Frame Time: .0083333``).
CAPTURE_FPS = 120.0
STYLES = ("neutral", "tired", "zombie", "old")
ACTIONS = ("walk", "run")

CMU31_NAMES: tuple[str, ...] = (
    "Hips",
    "LHipJoint", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase",
    "RHipJoint", "RightUpLeg", "RightLeg", "RightFoot", "RightToeBase",
    "LowerBack", "Spine", "Spine1", "Neck", "Neck1", "Head",
    "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", "LeftFingerBase", "LeftHandIndex1", "LThumb",
    "RightShoulder", "RightArm", "RightForeArm", "RightHand", "RightFingerBase", "RightHandIndex1", "RThumb",
)  # fmt: skip
CMU31_PARENTS = np.array(
    [-1, 0, 1, 2, 3, 4, 0, 6, 7, 8, 9, 0, 11, 12, 13, 14, 15, 13, 17, 18, 19, 20, 21, 20, 13, 24, 25, 26, 27, 28, 27],
    dtype=np.int64,
)
_CMU31_OFFSETS = np.array([
    [0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0], [2.10660, -1.59283, 1.11709], [2.03633, -5.59477, 0.0], [2.74354, -7.53782, 0.0],
    [0.09177, -0.25215, 1.99109],
    [0.0, 0.0, 0.0], [-1.86456, -1.59283, 1.11709], [-2.09328, -5.75123, 0.0], [-2.65375, -7.29113, 0.0],
    [-0.08891, -0.24428, 1.95541],
    [0.0, 0.0, 0.0], [-0.11002, 1.82513, -0.30878], [0.02136, 1.89008, 0.15052], [0.0, 0.0, 0.0],
    [-0.02611, 1.82648, 0.12298], [0.06033, 1.80858, -0.32888],
    [0.0, 0.0, 0.0], [3.64598, 0.79256, -0.42249], [4.92383, 0.0, 0.0], [2.65826, 0.0, 0.0], [0.0, 0.0, 0.0],
    [0.73343, 0.0, 0.0], [0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0], [-3.83899, 0.50520, -0.46242], [-4.63604, 0.0, 0.0], [-2.86243, 0.0, 0.0], [0.0, 0.0, 0.0],
    [-0.75891, 0.0, 0.0], [0.0, 0.0, 0.0],
])  # fmt: skip
_CMU31_END_SITES = {
    5: np.array([0.0, 0.0, 1.01710]),
    10: np.array([0.0, 0.0, 0.99928]),
    16: np.array([0.01403, 1.85203, -0.12607]),
    22: np.array([0.59131, 0.0, 0.0]),
    23: np.array([0.60034, 0.0, 0.60034]),
    29: np.array([-0.61185, 0.0, 0.0]),
    30: np.array([-0.62119, 0.0, 0.62119]),
}

#: The CMU MotionBuilder-2010 31-joint skeleton (subject 12's rest offsets, CMU units, Y up, facing +Z).
CMU31 = Skeleton(CMU31_NAMES, CMU31_PARENTS, _CMU31_OFFSETS, _CMU31_END_SITES)

_ROT_CHANNELS = ("Zrotation", "Yrotation", "Xrotation")
#: Channel layout of the release: 6 on Hips, Z Y X rotations on every other joint.
CMU31_CHANNELS: tuple[tuple[str, ...], ...] = (POSITION_CHANNELS + _ROT_CHANNELS,) + (_ROT_CHANNELS,) * 30
CMU31_ROTATION_ORDERS: tuple[str, ...] = ("ZYX",) * 31

_J = {name: k for k, name in enumerate(CMU31_NAMES)}
#: Frame 0 of every release file: the synthetic T-pose, as (Z, Y, X) degrees per joint (others zero).
TPOSE_PATTERN: dict[str, tuple[float, float, float]] = {
    "LeftUpLeg": (-21.0, 0.0, 0.0), "RightUpLeg": (21.0, 0.0, 0.0),
    "Neck": (0.0, 0.0, -16.0), "Neck1": (0.0, 0.0, 21.0), "Head": (0.0, 0.0, 11.0),
    "LeftArm": (-8.0, 0.0, 0.0), "RightArm": (8.0, 0.0, 0.0),
}  # fmt: skip


def tpose_euler() -> np.ndarray:
    """(31, 3) Euler angles (degrees, channel order Z Y X) of the release's T-pose frame."""
    euler = np.zeros((31, 3))
    for name, zyx in TPOSE_PATTERN.items():
        euler[_J[name]] = zyx
    return euler


@dataclass(frozen=True)
class Gait:
    """Parameters of one style x action (lengths in metres, angles in degrees)."""

    speed: float  # m/s along the path
    cadence: float  # gait cycles (two steps) per second
    duty: float  # stance fraction of a cycle per foot; < 0.5 gives a flight phase
    knee_stance: float  # knee flexion at mid-stance (sets the hip height)
    clearance: float  # peak ankle lift in swing
    bob: float  # peak-to-peak vertical root oscillation (twice per cycle)
    sway: float  # lateral root oscillation amplitude toward the stance foot
    step_width: float  # ankle's lateral offset from the hip joint's line (negative: under the body)
    circumduction: float  # outward bulge of the swing foot's path
    pelvis_yaw: float
    pelvis_roll: float
    pelvis_tilt: float  # forward tilt of the pelvis
    lean: float  # forward lean added by the spine (on top of pelvis_tilt)
    torso_roll: float  # side-to-side thorax roll amplitude, once per cycle
    neck: float  # neck flexion
    head_pitch: float  # head pitch relative to level (+ is down)
    head_roll: float  # constant sideways head tilt
    arm_flex: float  # mean shoulder flexion relative to hanging straight down (gravity)
    arm_swing: float  # shoulder flexion swing amplitude
    arm_abd: float  # shoulder abduction from hanging
    elbow: float  # mean elbow flexion
    elbow_swing: float
    wrist: float  # wrist droop
    shrug: float
    protraction: float  # shoulders rolled forward
    swing_dorsi: float  # toe-up of the swinging foot
    heel_off: float  # foot roll about the planted toe by toe-off (degrees)


_AMPLITUDES = ("knee_stance", "clearance", "bob", "sway", "circumduction", "pelvis_yaw", "pelvis_roll",
               "lean", "torso_roll", "neck", "head_pitch", "head_roll", "arm_flex", "arm_swing", "elbow",
               "elbow_swing", "wrist", "heel_off")  # fmt: skip

_NEUTRAL_WALK = Gait(
    speed=1.30, cadence=0.95, duty=0.61, knee_stance=15.0, clearance=0.07, bob=0.040, sway=0.022,
    step_width=-0.035, circumduction=0.0, pelvis_yaw=5.0, pelvis_roll=4.0, pelvis_tilt=4.0, lean=4.0,
    torso_roll=1.0, neck=0.0, head_pitch=3.0, head_roll=0.0, arm_flex=4.0, arm_swing=22.0, arm_abd=6.0,
    elbow=18.0, elbow_swing=10.0, wrist=5.0, shrug=0.0, protraction=0.0, swing_dorsi=8.0, heel_off=55.0,
)  # fmt: skip
_NEUTRAL_RUN = replace(
    _NEUTRAL_WALK, speed=3.0, cadence=1.40, duty=0.36, knee_stance=42.0, clearance=0.26, bob=0.055,
    sway=0.015, step_width=-0.05, pelvis_yaw=7.0, pelvis_roll=5.0, pelvis_tilt=7.0, lean=5.0,
    head_pitch=2.0, arm_flex=10.0, arm_swing=32.0, arm_abd=12.0, elbow=85.0, elbow_swing=15.0, swing_dorsi=12.0,
    heel_off=60.0,
)  # fmt: skip
_GAITS: dict[tuple[str, str], Gait] = {
    ("neutral", "walk"): _NEUTRAL_WALK,
    ("neutral", "run"): _NEUTRAL_RUN,
    ("tired", "walk"): replace(
        _NEUTRAL_WALK, speed=0.85, cadence=0.80, knee_stance=20.0, clearance=0.06, bob=0.025, sway=0.028,
        pelvis_yaw=3.0, pelvis_tilt=8.0, lean=24.0, neck=8.0, head_pitch=40.0, arm_flex=0.0, arm_swing=6.0,
        arm_abd=3.0, elbow=8.0, elbow_swing=3.0, wrist=2.0, shrug=-6.0, protraction=10.0, swing_dorsi=3.0,
        heel_off=40.0,
    ),  # fmt: skip
    ("tired", "run"): replace(
        _NEUTRAL_RUN, speed=2.2, cadence=1.25, duty=0.42, knee_stance=36.0, clearance=0.17, bob=0.04,
        pelvis_tilt=10.0, lean=20.0, neck=8.0, head_pitch=38.0, arm_flex=2.0, arm_swing=12.0, arm_abd=6.0,
        elbow=55.0, elbow_swing=6.0, shrug=-5.0, protraction=10.0, swing_dorsi=5.0,
    ),  # fmt: skip
    ("zombie", "walk"): replace(
        _NEUTRAL_WALK, speed=0.58, cadence=0.68, duty=0.66, knee_stance=6.0, clearance=0.04, bob=0.015,
        sway=0.065, step_width=0.02, circumduction=0.07, pelvis_yaw=2.0, pelvis_roll=-8.0, pelvis_tilt=3.0,
        lean=4.0, torso_roll=7.0, neck=8.0, head_pitch=15.0, head_roll=20.0, arm_flex=85.0, arm_swing=2.0,
        arm_abd=8.0, elbow=18.0, elbow_swing=2.0, wrist=30.0, shrug=6.0, protraction=6.0, swing_dorsi=0.0,
        heel_off=20.0,
    ),  # fmt: skip
    ("zombie", "run"): replace(
        _NEUTRAL_RUN, speed=1.6, cadence=1.10, duty=0.45, knee_stance=18.0, clearance=0.12, bob=0.03,
        sway=0.05, step_width=0.02, circumduction=0.07, pelvis_roll=-8.0, pelvis_tilt=4.0, lean=6.0,
        torso_roll=6.0, neck=8.0, head_pitch=15.0, head_roll=20.0, arm_flex=80.0, arm_swing=4.0, arm_abd=8.0,
        elbow=20.0, elbow_swing=3.0, wrist=30.0, shrug=6.0, protraction=6.0, swing_dorsi=0.0, heel_off=35.0,
    ),  # fmt: skip
    ("old", "walk"): replace(
        _NEUTRAL_WALK, speed=0.80, cadence=0.83, duty=0.66, knee_stance=20.0, clearance=0.06, bob=0.02,
        sway=0.035, step_width=0.01, pelvis_yaw=2.0, pelvis_roll=3.0, pelvis_tilt=7.0, lean=6.0, neck=10.0,
        head_pitch=8.0, arm_flex=8.0, arm_swing=9.0, arm_abd=8.0, elbow=28.0, elbow_swing=5.0, protraction=8.0,
        swing_dorsi=3.0, heel_off=35.0,
    ),  # fmt: skip
    ("old", "run"): replace(
        _NEUTRAL_RUN, speed=1.8, cadence=1.20, duty=0.45, knee_stance=30.0, clearance=0.12, bob=0.03,
        pelvis_tilt=9.0, lean=6.0, neck=10.0, head_pitch=8.0, arm_flex=10.0, arm_swing=14.0, elbow=70.0,
        protraction=8.0,
    ),  # fmt: skip
}


def gait(style: str, action: str) -> Gait:
    """The nominal parameters of a style and action (before per-clip variation)."""
    if style not in STYLES:
        raise ValueError(f"unknown synthetic style {style!r}; known: {', '.join(STYLES)}")
    if action not in ACTIONS:
        raise ValueError(f"unknown synthetic action {action!r}; known: {', '.join(ACTIONS)}")
    return _GAITS[style, action]


# ---------------------------------------------------------------------------------------------------------
# Rest frames. A joint's "clean" frame is its global rest rotation C_j; a pose is given as rotations A_j of
# each joint relative to its parent in clean axes (X left, Y up, Z forward), so local = C_p^-1 A_j C_j. The
# legs' clean frames straighten the release's 20-degree splay exactly, so the IK can assume straight bones.


def _clean_frames() -> np.ndarray:
    """Global rest rotations (31, 4) of the T-pose frame, with the thighs turned straight down."""
    local = euler_to_quat(tpose_euler(), "ZYX")
    for leg in ("LeftUpLeg", "RightUpLeg"):
        x, y = _CMU31_OFFSETS[_J[leg] + 1, :2]
        local[_J[leg]] = euler_to_quat(np.array([-np.arctan2(x, -y)]), "Z", degrees=False)  # thigh straight down
    glob = np.empty_like(local)
    for k in range(31):
        p = CMU31_PARENTS[k]
        glob[k] = local[k] if p < 0 else quat_multiply(glob[p], local[k])
    return glob


_CLEAN = _clean_frames()
_CLEAN_PARENT = np.stack([IDENTITY if p < 0 else _CLEAN[p] for p in CMU31_PARENTS])
_LEGS = {  # side -> (thigh, shank, foot, toe) joint indices, +1 left / -1 right
    1: (_J["LeftUpLeg"], _J["LeftLeg"], _J["LeftFoot"], _J["LeftToeBase"]),
    -1: (_J["RightUpLeg"], _J["RightLeg"], _J["RightFoot"], _J["RightToeBase"]),
}
_TOE_FLOOR_M = 0.025  # height of the toe joint over the floor with the foot flat
_FOOT_PITCH = 5.0  # degrees of plantarflexion of a "flat" foot (puts the toe joint ~2.5 cm below the ankle)
_TOE_VEC_M = quat_apply(_CLEAN[_J["LeftFoot"]], _CMU31_OFFSETS[_J["LeftToeBase"]]) * CMU_UNIT_M
_ANKLE_HEIGHT_M = _TOE_FLOOR_M - rotate_about(_TOE_VEC_M, np.radians(_FOOT_PITCH), "X")[1]
_PAD_S = 0.5  # seconds simulated beyond a gait cycle before and after the clip (plants, filters)


def _smooth_noise(rng: np.random.Generator, shape: tuple[int, ...], sigma_frames: float, std: float) -> np.ndarray:
    white = rng.standard_normal(shape)
    smooth = gaussian_filter1d(white, sigma_frames, axis=0, mode="reflect")
    return smooth * (std / max(float(smooth.std()), 1e-12))


def _frame_from_axes(y_axis: np.ndarray, z_hint: np.ndarray) -> np.ndarray:
    """Rotations (T, 4) whose Y column is ``y_axis`` and whose Z column lies toward ``z_hint`` (both (T, 3))."""
    return matrix_to_quat(two_vector_frame(y_axis, z_hint, axes="YZ")[0])


def _subject_bias(subject: str | None) -> np.ndarray:
    """Four personal factors of a subject (cadence, step width, arm swing, lean), stable across runs."""
    if not subject:
        return np.zeros(4)
    return np.random.default_rng(zlib.crc32(subject.encode())).uniform(-1.0, 1.0, 4)


def generate_clip(
    style: str,
    action: str,
    seed: int,
    seconds: float,
    fps: float = CAPTURE_FPS,
    *,
    subject: str | None = None,
) -> Motion:
    """A procedural clip on :data:`CMU31`: frame 0 is the release's T-pose, then ``round(seconds * fps)`` frames.

    Root positions are in CMU units (floor at y = 0). ``meta`` holds the drawn speed (m/s), cadence
    (cycles/s), style, action, seed and subject. ``subject`` adds small personal biases (cadence,
    step width, arm swing, lean) shared by all of that subject's clips.
    """
    g = gait(style, action)
    if not seconds > 0 or not fps > 0:
        raise ValueError(f"seconds and fps must be positive, got {seconds} and {fps}")
    rng = np.random.default_rng(seed)
    bias = _subject_bias(subject)
    # Draws in a fixed order, independent of style: one seed gives the same start, heading and turning curve
    # (and relative variations) for every style.
    speed_factor = rng.uniform(0.85, 1.15)
    amp = dict(zip(_AMPLITUDES, rng.uniform(0.9, 1.1, len(_AMPLITUDES)), strict=True))
    heading0 = rng.uniform(-np.pi, np.pi)
    start_xz = rng.uniform(-1.0, 1.0, 2)
    phase0 = rng.uniform(0.0, 1.0)
    turn_bias = rng.normal(0.0, np.radians(4.0))
    turn_amp = rng.uniform(0.0, np.radians(10.0), 3)
    turn_freq = rng.uniform(0.04, 0.25, 3)
    turn_phase = rng.uniform(0.0, 2 * np.pi, 3)
    speed_wobble = rng.uniform(0.0, 0.05), rng.uniform(0.05, 0.2), rng.uniform(0.0, 2 * np.pi)

    n = int(round(seconds * fps))
    pad = int(round((_PAD_S + 1.0 / (g.cadence * 0.85)) * fps))  # a whole gait cycle plus filter margin
    total = n + 2 * pad
    t = (np.arange(total) - pad) / fps
    noise = _smooth_noise(rng, (total, 14, 3), sigma_frames=0.12 * fps, std=0.6)

    g = replace(g, **{k: getattr(g, k) * v for k, v in amp.items()})
    g = replace(
        g, cadence=g.cadence * (1 + 0.04 * bias[0]), step_width=g.step_width + 0.012 * bias[1],
        arm_swing=g.arm_swing * (1 + 0.1 * bias[2]), lean=g.lean + 2.0 * bias[3],
    )  # fmt: skip
    speed0 = g.speed * speed_factor
    cadence0 = g.cadence * speed_factor**0.4

    # Ground path: speed, cadence, phase, heading, centre line.
    speed = speed0 * (1 + speed_wobble[0] * np.sin(2 * np.pi * speed_wobble[1] * t + speed_wobble[2]))
    cadence = cadence0 * (speed / speed0) ** 0.4
    phase = phase0 + np.cumsum(cadence) / fps
    phase -= phase[pad] - phase0
    omega = turn_bias + np.sum(turn_amp * np.sin(2 * np.pi * turn_freq * t[:, None] + turn_phase), axis=1)
    heading = np.cumsum(omega) / fps
    heading += heading0 - heading[pad]
    fwd = np.stack([np.sin(heading), np.zeros(total), np.cos(heading)], axis=1)
    left = np.stack([np.cos(heading), np.zeros(total), -np.sin(heading)], axis=1)
    centre = np.cumsum(speed[:, None] * fwd, axis=0) / fps
    centre += np.array([start_xz[0], 0.0, start_xz[1]]) - centre[pad]

    # Root: bob (twice per cycle), sway toward the stance foot, pelvis rotation.
    beta = g.duty
    bob_wave = (1 - np.cos(4 * np.pi * (phase - beta / 2))) / 2  # 0 at each mid-stance, 1 between
    l_thigh = np.linalg.norm(_CMU31_OFFSETS[[3, 8]], axis=1).mean() * CMU_UNIT_M
    l_shank = np.linalg.norm(_CMU31_OFFSETS[[4, 9]], axis=1).mean() * CMU_UNIT_M
    k_mid = np.radians(g.knee_stance)
    hip_mid = _ANKLE_HEIGHT_M + np.sqrt(l_thigh**2 + l_shank**2 + 2 * l_thigh * l_shank * np.cos(k_mid))
    # The stance hip joint sits below the root by its offset, turned by the pelvis tilt and (at mid-stance) roll.
    pelvis_mid = euler_to_quat(np.array([[g.pelvis_tilt, g.pelvis_roll]]), "XZ")
    hip_drop = quat_apply(pelvis_mid, _CMU31_OFFSETS[_J["LeftUpLeg"]] * CMU_UNIT_M)[0, 1]
    # Walking vaults over a stiff leg (highest at mid-stance); running compresses (lowest at mid-stance).
    root_y = hip_mid - hip_drop + g.bob * (bob_wave if beta < 0.5 else -bob_wave)
    cyc = 2 * np.pi * phase
    sway = g.sway * np.cos(cyc - np.pi * beta)
    root = centre + sway[:, None] * left
    root[:, 1] = root_y
    pelvis_yaw = -g.pelvis_yaw * np.cos(cyc)
    pelvis_roll = g.pelvis_roll * np.cos(cyc - np.pi * beta)
    w_root = euler_to_quat(np.stack([np.degrees(heading) + pelvis_yaw, np.full(total, g.pelvis_tilt),
                                     pelvis_roll], axis=1), "YXZ")  # fmt: skip

    a = {}  # joint index -> (T, 4) rotation relative to the parent's clean frame
    a[0] = w_root
    for side in (1, -1):
        a.update(_leg(side, g, phase, t, fps, centre, left, heading, root, w_root))

    # Torso: spine takes the lean and counter-rotates the pelvis, neck and head carry the style.
    torso_roll = g.torso_roll * np.cos(cyc - np.pi * beta)
    spine = np.stack([-1.5 * pelvis_yaw, np.full(total, g.lean), torso_roll - pelvis_roll], axis=1) / 3
    for k, name in enumerate(("LowerBack", "Spine", "Spine1")):
        a[_J[name]] = euler_to_quat(spine + noise[:, k], "YXZ")
    nod = 1.0 * np.cos(2 * cyc)
    neck = np.stack([np.full(total, g.neck), np.full(total, g.head_roll / 2)], 1)
    a[_J["Neck"]] = euler_to_quat(neck + noise[:, 3, :2], "XZ")
    head_rel = g.head_pitch - g.pelvis_tilt - g.lean - g.neck
    a[_J["Neck1"]] = euler_to_quat((head_rel + nod)[:, None] + noise[:, 4, :1], "X")
    a[_J["Head"]] = euler_to_quat(np.stack([np.full(total, g.head_roll / 2), -0.5 * nod], 1) + noise[:, 5, :2], "ZX")

    # Arms swing opposite to the legs: the left arm is forward when the right foot lands (phase 0.5).
    torso_pitch = g.pelvis_tilt + g.lean
    for side, off in ((1, 6), (-1, 10)):
        swing = -side * np.cos(cyc)  # +1: this arm forward
        flex = torso_pitch + g.arm_flex + g.arm_swing * swing
        hang = 82.0 - g.arm_abd
        prefix = "Left" if side > 0 else "Right"
        shoulder = np.stack([np.full(total, -side * g.protraction), np.full(total, side * g.shrug)], 1)
        a[_J[prefix + "Shoulder"]] = euler_to_quat(shoulder + noise[:, off, :2], "YZ")
        arm = np.stack([-flex, np.full(total, -side * hang)], 1)
        a[_J[prefix + "Arm"]] = euler_to_quat(arm + noise[:, off + 1, :2], "XZ")
        elbow = np.maximum(g.elbow + g.elbow_swing * swing, 0.0)
        a[_J[prefix + "ForeArm"]] = euler_to_quat((-side * elbow)[:, None] + noise[:, off + 2, :1], "Y")
        a[_J[prefix + "Hand"]] = euler_to_quat(np.full((total, 1), side * g.wrist) + noise[:, off + 3, :1], "Y")

    # Local rotations: C_parent^-1 * A_j * C_j (identity A where a joint is not driven).
    quats = np.empty((n, 31, 4))
    crop = slice(pad, pad + n)
    clean_parent_inv = quat_inverse(_CLEAN_PARENT)
    for k in range(31):
        rel = a[k][crop] if k in a else IDENTITY
        quats[:, k] = quat_multiply(quat_multiply(clean_parent_inv[k], rel), _CLEAN[k])
    euler = quat_to_euler(quats, "ZYX")
    euler = np.concatenate([tpose_euler()[None], euler])
    translations = np.broadcast_to(CMU31.offsets, (n + 1, 31, 3)).copy()
    translations[1:, 0] = root[crop] / CMU_UNIT_M
    translations[0, 0] = translations[1, 0]
    meta = {"style": style, "action": action, "seed": int(seed), "subject": subject or "",
            "speed_mps": float(speed0), "cadence_hz": float(cadence0), "synthetic": True}  # fmt: skip
    return Motion(CMU31, CMU31_CHANNELS, CMU31_ROTATION_ORDERS, euler, translations, float(fps),
                  source=f"synthetic:{style}/{action}/seed={seed}", meta=meta)  # fmt: skip


def _leg(
    side: int,
    g: Gait,
    phase: np.ndarray,
    t: np.ndarray,
    fps: float,
    centre: np.ndarray,
    left: np.ndarray,
    heading: np.ndarray,
    root: np.ndarray,
    w_root: np.ndarray,
) -> dict[int, np.ndarray]:
    """Relative rotations of one leg: footfalls on the ground, swing arcs, then two-bone IK to the ankle.

    Stance: the foot is planted flat, then (last 45% of stance) rolls about its planted toe joint up to
    ``heel_off`` degrees. Swing: the ankle travels from its toe-off point to the next plant along an
    eased, lifted arc. The foot keeps the heading it was planted with and turns during swing.
    """
    thigh_j, shank_j, foot_j, toe_j = _LEGS[side]
    toe_vec = quat_apply(_CLEAN[foot_j], _CMU31_OFFSETS[toe_j]) * CMU_UNIT_M  # ankle -> toe joint, foot at rest
    beta = g.duty
    foot_phase = phase if side > 0 else phase - 0.5
    step = np.floor(foot_phase).astype(np.int64)
    u = foot_phase - step
    steps = np.arange(step.min(), step.max() + 2)
    # Plant each step where the path is 40% into its stance: ahead of the hip at contact, behind at toe-off.
    t_plant = np.interp(steps + 0.4 * beta, foot_phase, t)
    hip_off = _CMU31_OFFSETS[thigh_j] * CMU_UNIT_M
    lateral = hip_off[0] + side * g.step_width
    toe_out = np.radians(7.0) * side

    def on_path(values: np.ndarray) -> np.ndarray:
        return np.stack([np.interp(t_plant, t, values[:, k]) for k in range(3)], axis=1)

    plant_yaw = np.interp(t_plant, t, heading)
    plant_fwd = np.stack([np.sin(plant_yaw), np.zeros_like(plant_yaw), np.cos(plant_yaw)], axis=1)
    plants = on_path(centre) + hip_off[2] * plant_fwd + lateral * on_path(left)
    plants[:, 1] = _ANKLE_HEIGHT_M
    toes = plants + rotate_about(rotate_about(toe_vec, np.radians(_FOOT_PITCH), "X"), plant_yaw + toe_out, "Y")
    k0, k1 = step - steps[0], step - steps[0] + 1

    swing = u >= beta
    s = np.where(swing, (u - beta) / (1 - beta), 0.0)
    ease = (1 - np.cos(np.pi * s)) / 2
    yaw = np.where(swing, plant_yaw[k0] + (plant_yaw[k1] - plant_yaw[k0]) * ease, plant_yaw[k0])
    knee_fwd = np.stack([np.sin(yaw + toe_out / 2), np.zeros_like(yaw), np.cos(yaw + toe_out / 2)], 1)
    l1 = np.linalg.norm(_CMU31_OFFSETS[shank_j]) * CMU_UNIT_M
    l2 = np.linalg.norm(_CMU31_OFFSETS[foot_j]) * CMU_UNIT_M
    hip = root + quat_apply(w_root, hip_off)
    reach = np.sqrt(l1**2 + l2**2 + 2 * l1 * l2 * np.cos(np.radians(4.0)))

    def out_of_reach(target: np.ndarray) -> np.ndarray:
        """How far each ankle target must rise to come within the leg's reach (0 where it is)."""
        r = target - hip
        horiz2 = np.minimum(r[:, 0] ** 2 + r[:, 2] ** 2, (0.999 * reach) ** 2)
        return np.maximum(-np.sqrt(reach**2 - horiz2) - r[:, 1], 0.0)

    # Stance: flat, then rolling about the planted toe; where the ankle must rise further than the roll
    # takes it, roll further (a few fixed-point steps: needed height -> pitch -> ankle on the toe's circle).
    pre = 0.45 * beta
    pitch = _FOOT_PITCH + g.heel_off * np.clip((u - beta + pre) / pre, 0, 1) ** 2
    stance_ankle = toes[k0] - rotate_about(rotate_about(toe_vec, np.radians(pitch), "X"), yaw + toe_out, "Y")
    pivot = ~swing & (u > 0.4 * beta)
    amp, phi = np.hypot(toe_vec[1], toe_vec[2]), np.arctan2(-toe_vec[1], toe_vec[2])  # rise = amp sin(p + phi)
    for _ in range(4):
        need = out_of_reach(stance_ankle) * pivot
        if not need.any():
            break
        height = stance_ankle[:, 1] + need - toes[k0, 1]
        rolled = np.degrees(np.arcsin(np.clip(height / amp, -1.0, 0.99)) - phi)
        pitch = np.where(need > 0, np.maximum(rolled, pitch), pitch)
        stance_ankle = toes[k0] - rotate_about(rotate_about(toe_vec, np.radians(pitch), "X"), yaw + toe_out, "Y")

    # Swing: from where stance left the ankle (and its pitch) to the next plant, lifted.
    idx = np.arange(len(u))
    last = np.maximum.accumulate(np.where(swing, 0, idx))  # last stance frame (0 before the first)
    start = stance_ankle[last]
    swing_ankle = start + (plants[k1] - start) * ease[:, None]
    swing_ankle[:, 1] += g.clearance * np.sin(np.pi * s**0.75)
    swing_ankle += (side * g.circumduction * np.sin(np.pi * s))[:, None] * left
    swing_pitch = _FOOT_PITCH + (pitch[last] - _FOOT_PITCH) * np.clip(1 - 2.5 * s, 0, 1) ** 2
    pitch = np.where(swing, swing_pitch - g.swing_dorsi * np.sin(np.pi * s), pitch)
    target = np.where(swing[:, None], swing_ankle, stance_ankle)

    # Two-bone IK in world space; the knee bends toward the foot's heading (with half its toe-out).
    raise_m = out_of_reach(target)  # what is still out of reach (landing in front, early swing) rises
    ankle = target + raise_m[:, None] * np.array([0.0, 1.0, 0.0])
    r = ankle - hip
    d = np.linalg.norm(r, axis=1)
    over = d > reach  # only where the target is too far out horizontally
    r[over] *= (reach / d[over])[:, None]
    ankle, d = hip + r, np.minimum(d, reach)
    knee = np.arccos(np.clip((d**2 - l1**2 - l2**2) / (2 * l1 * l2), -1.0, 1.0))
    gamma = np.arctan2(l2 * np.sin(knee), l1 + l2 * np.cos(knee))
    r_hat = r / d[:, None]
    n_perp = knee_fwd - np.sum(knee_fwd * r_hat, axis=1, keepdims=True) * r_hat
    n_perp /= np.linalg.norm(n_perp, axis=1, keepdims=True)
    thigh_dir = np.cos(gamma)[:, None] * r_hat + np.sin(gamma)[:, None] * n_perp
    shank_dir = (ankle - (hip + l1 * thigh_dir)) / l2
    w_thigh = _frame_from_axes(-thigh_dir, n_perp)
    w_shank = _frame_from_axes(-shank_dir, n_perp)

    # Where the ankle still had to rise: heel up behind, toe up in front (landing on the heel).
    ahead = np.sum((ankle - hip) * knee_fwd, axis=1)
    heel_up = np.degrees(np.arcsin(np.clip(raise_m / np.linalg.norm(toe_vec), 0.0, 0.95)))
    toe_up = np.degrees(raise_m / 0.12).clip(max=20.0)
    w_ahead = 0.5 * (1 + np.tanh(ahead / 0.03))
    pitch = (pitch + gaussian_filter1d((1 - w_ahead) * heel_up - w_ahead * toe_up, 0.02 * fps)).clip(max=80.0)
    w_foot = euler_to_quat(np.stack([np.degrees(yaw + toe_out), pitch], axis=1), "YX")
    toe_bend = np.clip(pitch - _FOOT_PITCH, 0.0, 40.0)  # toes stay on the floor while the heel is up
    return {
        thigh_j: quat_multiply(quat_inverse(w_root), w_thigh),
        shank_j: quat_multiply(quat_inverse(w_thigh), w_shank),
        foot_j: quat_multiply(quat_inverse(w_shank), w_foot),
        toe_j: euler_to_quat(-toe_bend[:, None], "X"),
    }


def write_dataset(out_dir: Path, spec: dict, seed: int) -> list[dict]:
    """Write ``out_dir/{style}_{action}_{subject}_{k:03d}.bvh`` for every style x action x clip, and ``labels.tsv``.

    spec keys (all optional): ``clips_per_style`` (clips per style and action, default 4), ``styles``
    (default neutral, tired, zombie), ``actions`` (default walk, run), ``seconds`` (a number, or
    ``[low, high]`` drawn per clip; default 6), ``subjects`` (how many subjects the clips rotate over,
    named syn01, syn02, ..., or a list of names; default 3).
    Other keys are ignored. Returns the labels rows (path relative to ``out_dir``, action, style,
    subject, skeleton, fps as a float). The same seed writes byte-identical files.
    """
    from reslgan.mocap import bvh
    from reslgan.common.atomic import write_text

    out_dir = Path(out_dir)
    n_clips = int(spec.get("clips_per_style", 4))
    styles = list(spec.get("styles") or ("neutral", "tired", "zombie"))
    actions = list(spec.get("actions") or ("walk", "run"))
    subjects = spec.get("subjects", 3)
    names = [str(x) for x in subjects] if isinstance(subjects, list | tuple) else None
    n_subjects = len(names) if names is not None else int(subjects)
    seconds = spec.get("seconds", 6.0)
    lo, hi = (float(seconds[0]), float(seconds[1])) if isinstance(seconds, list | tuple) else (float(seconds),) * 2
    if n_clips < 1 or n_subjects < 1 or not 0 < lo <= hi:
        raise ValueError(f"synthetic spec needs clips_per_style >= 1, subjects >= 1, 0 < seconds; got {spec}")
    for style in styles:
        for action in actions:
            gait(style, action)  # validates both names before anything is written
    out_dir.mkdir(parents=True, exist_ok=True)
    rows: list[dict] = []
    for action in actions:
        for style in styles:
            for k in range(n_clips):
                # Each clip's seed depends on (seed, action, style, k) only, so growing the spec keeps old clips.
                key = (zlib.crc32(action.encode()), zlib.crc32(style.encode()), k)
                clip_seed = int(np.random.SeedSequence(int(seed), spawn_key=key).generate_state(1)[0])
                length = lo if hi == lo else float(np.random.default_rng(clip_seed).uniform(lo, hi))
                subject = names[k % n_subjects] if names else f"syn{k % n_subjects + 1:02d}"
                motion = generate_clip(style, action, clip_seed, length, CAPTURE_FPS, subject=subject)
                name = f"{style}_{action}_{subject}_{k:03d}.bvh"
                bvh.write(motion, out_dir / name)
                rows.append({"path": name, "action": action, "style": style, "subject": subject,
                             "skeleton": SKELETON_FAMILY, "fps": CAPTURE_FPS})  # fmt: skip
    header = ("path", "action", "style", "subject", "skeleton", "fps")
    lines = ["\t".join(header)] + [
        "\t".join(f"{row[c]:g}" if c == "fps" else str(row[c]) for c in header) for row in rows
    ]
    write_text(out_dir / "labels.tsv", "\n".join(lines) + "\n")
    return rows


__all__ = [
    "ACTIONS", "CAPTURE_FPS", "CMU31", "CMU31_CHANNELS", "CMU31_NAMES", "CMU31_PARENTS", "CMU31_ROTATION_ORDERS",
    "Gait", "SKELETON_FAMILY", "STYLES", "TPOSE_PATTERN", "gait", "generate_clip", "tpose_euler", "write_dataset",
]  # fmt: skip
