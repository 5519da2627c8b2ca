"""Foot-contact cleanup: pin the feet where the input had them planted, then re-solve the legs.

A network's output slides its feet a little even where the input motion's feet were planted. Here each
contact segment of the INPUT (``features.foot_contacts``) locks that joint's horizontal position to
where the output had it on average over the segment, blending in and out over a few frames so the pin
never jumps (given the input as ``reference``, the pin moves as the input's foot did within the segment,
so a planted foot keeps its natural roll and a clean input passes through unchanged; without it the pin
is frozen). With the reference, a planted foot more than 1 cm above or below the input's is
also moved to within 1 cm of the input's height, so it touches the floor where the input's does; on no
frame of the contact does it stand more than 2 cm off that (so it leaves the floor when the input's does),
or under the input's floor. Where no contact holds it, a swing foot near the floor is raised to the input's
height where it swung lower (``swing_lifts``). The leg then follows by analytic two-bone IK (hip fixed, knee
in the plane the output's knee chose), so the thigh and shin keep their lengths exactly and the toe is carried
with the ankle and turned towards its own pin. A target that would straighten the leg into its last few
centimetres of reach is reached only softly (``soft_reach``), so the knee keeps a bend rather than snapping
straight. Only the legs move; everything else is the output unchanged.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from reslgan.data.features import clip_rest_heights
from reslgan.data.filters import gaussian_taps, scipy_radius, smooth
from reslgan.mocap.skeleton import CANONICAL, CONTACT_JOINTS

_EPS = 1e-9
#: (hip, knee, ankle, toe) joint indices and the contact columns (ankle, toe) of each leg.
_LEGS = (
    (CANONICAL.index("LeftUpLeg"), CANONICAL.index("LeftLeg"), CANONICAL.index("LeftFoot"),
     CANONICAL.index("LeftToeBase"), 0, 1),
    (CANONICAL.index("RightUpLeg"), CANONICAL.index("RightLeg"), CANONICAL.index("RightFoot"),
     CANONICAL.index("RightToeBase"), 2, 3),
)  # fmt: skip
assert tuple(leg[k] for leg in _LEGS for k in (2, 3)) == CONTACT_JOINTS
#: The joints whose rotations the fix changes, parents first (``kinematics.refit_chain``): hip, knee, ankle.
LEG_JOINTS = [j for leg in _LEGS for j in leg[:3]]
#: A planted output joint within this much (m) of the input's height is left at its height (``height_offsets``).
LIFT_MARGIN_M = 0.01
#: On every frame a contact holds, a planted output joint stands within this much (m) of its segment's height
#: (``height_offsets``).
HEIGHT_BAND_M = 0.02
#: Swing clearance (``swing_lifts``): where no contact holds it fully, an output ankle or toe this low (m) above the
#: input's floor is lifted fully to the input's same joint, one above the second value not at all.
CLEARANCE_NEAR_M = (0.05, 0.08)
#: The Gaussian (frames) that smooths each swing lift, taken over its running maximum so it falls short by little.
CLEARANCE_SIGMA = 2.0
#: The last stretch (m) of a leg's reach that the fix eases into rather than reaching (``soft_reach``).
SOFT_REACH_M = 0.04


def contact_segments(contact: np.ndarray) -> list[tuple[int, int]]:
    """Runs of contact as ``[(start, stop), ...]`` half-open frame ranges, from a (T,) 0/1 column."""
    on = np.concatenate([[False], np.asarray(contact) > 0.5, [False]])
    edges = np.flatnonzero(np.diff(on.astype(np.int8)))
    return [(int(a), int(b)) for a, b in zip(edges[0::2], edges[1::2], strict=True)]


class Held(NamedTuple):
    """Which contact segment holds each frame of one joint, and how strongly (``segment_weights``)."""

    segments: list[tuple[int, int]]  # the contact segments, half-open frame ranges
    owner: np.ndarray  # (T,) index into segments, -1 where none holds the frame
    weights: np.ndarray  # (T,) 0..1


def segment_weights(contact: np.ndarray, blend: int) -> Held:
    """The contact segments of a (T,) 0/1 column, and per frame which segment holds it and how strongly: 1 inside
    a segment, ramping down (smoothstep) over ``blend`` frames either side; where the ramps of two segments
    overlap, the stronger one holds the frame. The pins and the height offsets share it.
    """
    t = len(contact)
    owner, weights, frames = np.full(t, -1), np.zeros(t), np.arange(t)
    segments = contact_segments(contact)
    for k, (start, stop) in enumerate(segments):
        dist = np.maximum(start - frames, frames - (stop - 1)).clip(min=0)  # frames outside [start, stop)
        ramp = np.clip(1.0 - dist / (blend + 1), 0.0, 1.0)
        w = ramp * ramp * (3.0 - 2.0 * ramp)
        stronger = w > weights
        owner[stronger], weights[stronger] = k, w[stronger]
    return Held(segments, owner, weights)


def pin_targets(positions: np.ndarray, held: Held, reference: np.ndarray | None = None) -> np.ndarray:
    """Horizontal pin positions (T, 2) [x, z] for one joint (T, 3); their weights are ``held.weights``.

    Inside a segment the pin is the joint's mean position over the segment, ramping in and out with the weights
    (``segment_weights``). With ``reference`` (T, 3), the same joint in the input motion, the pin moves as the
    reference moved within the segment (and sits where the output's joint is on average, less that motion): the
    output foot keeps the input's own small roll and settle during a contact instead of being frozen (a clean
    input then passes through unchanged). Why the mean and not the segment start: G's planted feet drift 2-3 cm
    forward through a stance; a pin at the start pulled every one back by half that on average, the two-bone IK
    straightened the knee to reach it, and old walks read as neutral (docs/results.md, "Tried and dropped").
    """
    pins = np.zeros((positions.shape[0], 2))
    ref = None if reference is None else np.asarray(reference, dtype=np.float64)[:, [0, 2]]
    for k, (start, stop) in enumerate(held.segments):
        mine = held.owner == k
        if ref is None:
            pins[mine] = positions[start:stop, [0, 2]].mean(0)
        else:
            moved = ref - ref[start]  # the input foot's own motion since the segment start
            pins[mine] = ((positions[start:stop, [0, 2]] - moved[start:stop]).mean(0) + moved)[mine]
    return pins


def height_offsets(
    joint: np.ndarray,
    reference: np.ndarray,
    held: Held,
    margin_m: float,
    band_m: float = HEIGHT_BAND_M,
    floor: float | None = None,
) -> np.ndarray:
    """How far (m, per frame) one planted output joint (T, 3) stands above the input's (T, 3): what to lower it by.

    Per contact segment one constant: the joint's mean height over the segment above the input's (below: < 0),
    shrunk towards 0 by ``margin_m`` (a foot within that of the input's height is left alone). On each frame the
    segment holds (as the pins; the caller ramps it with the pin weight), the joint is then moved by more where it
    would still stand more than ``band_m`` above or below the input's plus that constant. Why constant: a foot moved
    by the same amount through its stance keeps its own roll, and the swing stays as G made it. Why the band: G
    lifted a foot 3 cm before the input's at the end of a stance, so the output's foot left the floor early and
    touched down twice (docs/results.md). ``floor`` (m): the input's rest height of this joint type; a
    held joint is then never left below it, or below the input's joint where that is lower. Why: G pressed its
    planted toes 1-2 cm under the input's floor (active, tired), the output's own floor estimate sank with them,
    and a toe rising at the end of a stance read as lifted off and down again (docs/results.md).
    """
    offsets = np.zeros(joint.shape[0])
    above = joint[:, 1] - reference[:, 1]
    for k, (start, stop) in enumerate(held.segments):
        mean = float(np.mean(above[start:stop]))
        mine = held.owner == k
        constant = np.sign(mean) * max(0.0, abs(mean) - margin_m)
        offsets[mine] = above[mine] - np.clip(above[mine] - constant, -band_m, band_m)
        if floor is not None:  # what it may be lowered by: down to the floor, or to the input's joint if lower
            lowest = np.minimum(floor, reference[mine, 1])
            offsets[mine] = np.minimum(offsets[mine], joint[mine, 1] - lowest)
    return offsets


def swing_lifts(
    height: np.ndarray,
    reference: np.ndarray,
    weights: np.ndarray,
    floor: float,
    margin_m: float = 0.0,
    near_m: tuple[float, float] = CLEARANCE_NEAR_M,
    sigma: float = CLEARANCE_SIGMA,
) -> np.ndarray:
    """How far (m, per frame) to raise one output joint, of heights ``height`` (T,), where no contact holds it
    fully (``weights`` < 1): up to the input joint's height ``reference`` (T,) less ``margin_m``, where the output's
    is near the input's ``floor`` (all of it below ``near_m[0]`` above it, none above ``near_m[1]``).

    Why: outside the input's contacts G swung feet lower than the input's, most in the 0.2 s beside a touch-down
    (old shuffles; on runs 2-4 cm lower): a foot low and fast where the input's is lifted reads as sliding on the
    floor, and no pin can hold it, since the input's foot is not planted there (docs/results.md). The lift
    is smoothed (``sigma`` frames) over its running maximum (window 2 ceil(sigma) + 1), so it adds no kink the
    jitter sees and falls short of what is asked by little (under 2 mm of a 5-cm lift). A foot high above the floor
    is left as G swung it.
    """
    above = height - floor
    gate = np.clip((near_m[1] - above) / (near_m[1] - near_m[0]), 0.0, 1.0)
    need = np.clip(reference - margin_m - height, 0.0, None) * gate * (weights < 1.0)
    if sigma <= 0 or not need.any():
        return need
    r = int(np.ceil(sigma))
    padded = np.pad(need, r, mode="edge")
    envelope = np.lib.stride_tricks.sliding_window_view(padded, 2 * r + 1).max(axis=1)
    return smooth(envelope, gaussian_taps(sigma, scipy_radius(sigma)))


def soft_reach(
    hip: np.ndarray, knee: np.ndarray, ankle: np.ndarray, target: np.ndarray, soft_m: float = SOFT_REACH_M
) -> np.ndarray:
    """``target`` (T, 3) for the ankle, brought towards the hip where reaching it would straighten the leg into the
    last ``soft_m`` of its reach (thigh + shin): the reach there eases towards full along
    ``full - soft_m * exp(-(d - (full - soft_m)) / soft_m)`` (soft IK) and never grows past the leg's own
    (``ankle``'s) when that is longer. ``soft_m = 0``: the target unchanged.

    Why: near full extension the knee moves centimetres for every millimetre of reach. Lowering a pushing-off
    foot by 1 cm straightened G's bent stance knee and swung it 4-5 cm back and 4 cm sideways, and a tired walk
    read as neutral (docs/results.md, "Tried and dropped"). The ankle then stands up to ``soft_m / e`` (1.5 cm)
    short of the target, or, where G's leg is already straighter than the eased reach, where G's own leg reaches.
    """
    if soft_m <= 0:
        return target
    full = np.linalg.norm(knee - hip, axis=-1) + np.linalg.norm(ankle - knee, axis=-1)
    reach = target - hip
    wanted = np.linalg.norm(reach, axis=-1)
    start = full - soft_m
    eased = np.where(wanted > start, start + soft_m * (1.0 - np.exp(-(wanted - start) / soft_m)), wanted)
    granted = np.minimum(wanted, np.maximum(eased, np.linalg.norm(ankle - hip, axis=-1)))
    return hip + reach * (granted / np.maximum(wanted, _EPS))[:, None]


def two_bone_ik(
    hip: np.ndarray, knee: np.ndarray, ankle: np.ndarray, target: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Analytic two-bone IK, vectorised over frames: new (knee, ankle) (T, 3) reaching for ``target``.

    The thigh and shin keep their per-frame lengths exactly; the knee stays in the plane through the
    hip-target line that holds the original knee (its bend direction). A target out of reach is pulled
    onto the reachable shell along the hip-target line.
    """
    l1 = np.linalg.norm(knee - hip, axis=-1)
    l2 = np.linalg.norm(ankle - knee, axis=-1)
    reach = target - hip
    d = np.linalg.norm(reach, axis=-1)
    u = np.where(d[:, None] > _EPS, reach / np.maximum(d, _EPS)[:, None], ankle - hip)
    u = u / np.maximum(np.linalg.norm(u, axis=-1, keepdims=True), _EPS)
    d = np.clip(d, np.abs(l1 - l2) + 1e-6, l1 + l2 - 1e-6)
    # Knee bend direction: the original knee's offset perpendicular to the hip-target line.
    bend = knee - hip
    bend = bend - np.sum(bend * u, axis=-1, keepdims=True) * u
    norm = np.linalg.norm(bend, axis=-1)
    fallback = np.cross(u, np.array([1.0, 0.0, 0.0]))  # knee forward (+Z) for a leg pointing down
    bend = np.where((norm > 1e-6)[:, None], bend / np.maximum(norm, _EPS)[:, None], fallback)
    bend = bend / np.maximum(np.linalg.norm(bend, axis=-1, keepdims=True), _EPS)
    along = (l1**2 - l2**2 + d**2) / (2.0 * d)
    height = np.sqrt(np.maximum(l1**2 - along**2, 0.0))
    new_knee = hip + along[:, None] * u + height[:, None] * bend
    new_ankle = hip + d[:, None] * u
    return new_knee, new_ankle


def fix_foot_contacts(
    positions: np.ndarray,
    contacts: np.ndarray,
    fps: float,
    blend_s: float = 0.2,
    *,
    reference: np.ndarray | None = None,
    lift_margin_m: float = LIFT_MARGIN_M,
    soft_reach_m: float = SOFT_REACH_M,
    above_floor: bool = True,
    swing_margin_m: float | None = 0.0,
) -> np.ndarray:
    """Output positions (T, 21, 3) with the feet pinned during the input's contact segments.

    positions: stylised joint positions (metres, canonical order); contacts: (T, 4) 0/1 for
    LeftFoot, LeftToeBase, RightFoot, RightToeBase, taken from the INPUT motion (the content's foot
    plants are what the style keeps). reference: the input's positions (T, 21, 3), optional: pins
    then follow the input foot's own motion within each contact (see ``pin_targets``); the contact
    detector's 0.5 m/s threshold lets planted joints of clean captures travel 2-9 cm in a segment
    (CMU 12_01), which a frozen pin would undo. With ``reference`` a planted joint more than ``lift_margin_m``
    above or below the input's (its mean over the segment) is also moved by that excess (``height_offsets``):
    G lifted a CMU performer's right foot 4-6 cm through its stances, so it hovered and never touched down
    (docs/results.md); on every frame of a contact it then stands within ``HEIGHT_BAND_M`` of that; without
    ``reference`` heights are left as they are. A target in the last ``soft_reach_m`` of a leg's reach is eased
    into (``soft_reach``: the knee keeps a bend). With ``reference`` and ``above_floor`` a held joint never stands
    below the reference's floor (``features.clip_rest_heights`` of its joint type) unless the reference's joint
    does. With ``reference`` and ``swing_margin_m`` (None: off), a foot no contact holds fully is kept no lower
    than the input's less that margin where it is near the floor (``swing_lifts``). Bone lengths of every bone
    are unchanged, frame by frame. blend_s: the ramp in and out of a pin; 0.2 s rather than 0.1 s added a third
    less joint acceleration at the same skating (val walks, default model: jitter 1.216 -> 1.186 x the input's,
    skating 0.322 -> 0.321; 0.3 s: 1.202).
    """
    positions = np.asarray(positions, dtype=np.float64)
    contacts = np.asarray(contacts)
    if positions.ndim != 3 or positions.shape[1:] != (len(CANONICAL), 3):
        raise ValueError(f"positions must be (T, {len(CANONICAL)}, 3), got {positions.shape}")
    if contacts.shape != (positions.shape[0], len(CONTACT_JOINTS)):
        raise ValueError(f"contacts must be ({positions.shape[0]}, {len(CONTACT_JOINTS)}), got {contacts.shape}")
    if reference is not None:
        reference = np.asarray(reference, dtype=np.float64)
        if reference.shape != positions.shape:
            raise ValueError(f"reference must be {positions.shape} like positions, got {reference.shape}")
    blend = max(1, int(round(blend_s * fps)))
    rest = None if reference is None else clip_rest_heights(reference)
    floors = rest if rest is not None and above_floor else (None, None)
    out = positions.copy()
    for hip_j, knee_j, ankle_j, toe_j, c_ankle, c_toe in _LEGS:
        hip, knee, ankle, toe = (positions[:, j] for j in (hip_j, knee_j, ankle_j, toe_j))
        if not (contacts[:, c_ankle] > 0.5).any() and not (contacts[:, c_toe] > 0.5).any():
            continue
        ref_a = None if reference is None else reference[:, ankle_j]
        ref_t = None if reference is None else reference[:, toe_j]
        held_a, held_t = segment_weights(contacts[:, c_ankle], blend), segment_weights(contacts[:, c_toe], blend)
        pin_a, pin_t = pin_targets(ankle, held_a, ref_a), pin_targets(toe, held_t, ref_t)
        w_a, w_t = held_a.weights, held_t.weights
        # Ankle displacement: its own pin, else (heel up, toe down) the toe pin's shift carries the ankle.
        toe_share = (1.0 - w_a) * w_t
        shift = np.zeros_like(ankle)
        shift[:, [0, 2]] = w_a[:, None] * (pin_a - ankle[:, [0, 2]]) + toe_share[:, None] * (pin_t - toe[:, [0, 2]])
        if reference is not None:  # a planted foot above or below the input's is moved onto the input's floor
            drop_a = height_offsets(ankle, ref_a, held_a, lift_margin_m, floor=floors[0])
            drop_t = height_offsets(toe, ref_t, held_t, lift_margin_m, floor=floors[1])
            shift[:, 1] = -(w_a * drop_a + toe_share * drop_t)
        moved = (w_a > 0) | (w_t > 0)
        new_knee, new_ankle = two_bone_ik(hip, knee, ankle, soft_reach(hip, knee, ankle, ankle + shift, soft_reach_m))
        new_knee = np.where(moved[:, None], new_knee, knee)
        new_ankle = np.where(moved[:, None], new_ankle, ankle)
        # Toe: carried with the ankle, then turned about it towards its pin (foot length kept).
        carried = toe + (new_ankle - ankle)
        wanted = carried.copy()
        wanted[:, [0, 2]] += w_t[:, None] * (pin_t - carried[:, [0, 2]])
        if reference is not None:
            wanted[:, 1] += w_t * (toe[:, 1] - drop_t - carried[:, 1])
        new_toe = np.where(moved[:, None], _turn_toe(ankle, toe, new_ankle, wanted), toe)
        if reference is not None and swing_margin_m is not None:  # a swing foot kept no lower than the input's
            new_knee, new_ankle, new_toe = _lift_swing(
                hip, new_knee, new_ankle, new_toe, ref_a, ref_t, (w_a, w_t), rest, swing_margin_m, soft_reach_m
            )
        out[:, knee_j], out[:, ankle_j], out[:, toe_j] = new_knee, new_ankle, new_toe
    return out


def _lift_swing(
    hip: np.ndarray, knee: np.ndarray, ankle: np.ndarray, toe: np.ndarray, ref_ankle: np.ndarray,
    ref_toe: np.ndarray, weights: tuple[np.ndarray, np.ndarray], rest: tuple[float, float],
    margin_m: float, soft_m: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """One leg's (knee, ankle, toe) with the ankle and toe raised by their ``swing_lifts``: the ankle by IK (hip
    fixed, soft reach), the toe carried with it and turned towards its own lift (foot length kept). The ankle is
    free only where neither pin holds its foot: raised while the toe is held (heel up), it pitched the foot about
    the toe and lifted the toe off its contact (train runs, seed 0: contacts kept 0.978 -> 0.971; with this 0.977)."""
    lift_a = swing_lifts(ankle[:, 1], ref_ankle[:, 1], np.maximum(*weights), rest[0], margin_m)
    lift_t = swing_lifts(toe[:, 1], ref_toe[:, 1], weights[1], rest[1], margin_m)
    lifted = (lift_a > 0) | (lift_t > 0)
    if not lifted.any():
        return knee, ankle, toe
    target = ankle.copy()
    target[:, 1] += lift_a
    new_knee, new_ankle = two_bone_ik(hip, knee, ankle, soft_reach(hip, knee, ankle, target, soft_m))
    new_knee = np.where(lifted[:, None], new_knee, knee)
    new_ankle = np.where(lifted[:, None], new_ankle, ankle)
    wanted = toe.copy()
    wanted[:, 1] += lift_t
    new_toe = np.where(lifted[:, None], _turn_toe(ankle, toe, new_ankle, wanted), toe)
    return new_knee, new_ankle, new_toe


def _turn_toe(ankle: np.ndarray, toe: np.ndarray, new_ankle: np.ndarray, wanted: np.ndarray) -> np.ndarray:
    """The toe (T, 3) one foot length from ``new_ankle``, pointing at ``wanted`` (the foot's own direction where
    ``wanted`` is the new ankle itself): the foot keeps its length whatever the ankle did."""
    foot = toe - ankle
    length = np.linalg.norm(foot, axis=-1, keepdims=True)
    direction = wanted - new_ankle
    dnorm = np.linalg.norm(direction, axis=-1, keepdims=True)
    direction = np.where(dnorm > _EPS, direction / np.maximum(dnorm, _EPS), foot / np.maximum(length, _EPS))
    return new_ankle + length * direction
