"""The way back from the canonical skeleton: a stylised canonical motion written on the input's own rig.

``reslgan.mocap.retarget`` reads a rig's world joint positions and fits the canonical 21 joints to them; this is its
inverse, for ``reslgan stylize`` (``--rig own``, the default). Every source joint plays one of three roles,
fixed by the joint map (``rig_roles``, which ``reslgan inspect`` prints):

- **driven**: a joint the map names, or one between two mapped joints (a chain the map collapses: Mixamo's
  Spine below its Spine1, a clavicle between the chest and the upper arm). It takes the world rotation change
  of the canonical joint whose bone it lies on, ``G_out G_in^-1`` (the stylised motion's global rotation
  against the input's, both from the same IK), applied to its own world rotation. So its bones turn exactly as
  the canonical bones turn, its twist is the input's carried along, and a collapsed chain turns as one.
- **kept**: a joint with no mapped joint below it (fingers, twist bones, props, End joints) or above the hips,
  and the joints the map puts on a canonical leaf (head, toes, hand index): its local rotation is the input's,
  exactly (the canonical skeleton knows nothing of them).
- the **mover** (the hips, or the nearest joint above them with position channels) carries the path: its
  translation is set so the rig's hip joints' midpoint follows the canonical output's, in the rig's units and
  up axis (``retarget`` put the canonical hips there, so this is the input's path plus the style's change).

The feet: the canonical output has its feet pinned where the input planted them (``reslgan.inference.footfix``), and
the rig's legs turn exactly as the canonical legs do, so that fix is carried over as it is: the rig's output
read back by ``retarget`` is the canonical output (0.00 cm on CMU MB-2010, Xia, Daz and iClone files; on
Bandai and m21 ~1 cm at the hand index only, whose End Site has zero length, so its direction is undefined).
Re-solving the rig's legs onto the canonical ankles' moves was tried and left out: on seven real files its
skating, measured on the rig's own toes, was no lower (0.115-0.337 against 0.119-0.329 without).

Frames: the canonical motion runs at the model's rate; it is sampled at the rig's own frame times (slerp), so
the output has the input's frame time and, with the input's timing, its frame count; kept joints then hold
the input's own Euler values. Joint names, order, OFFSETs and CHANNELS are the input's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reslgan.mocap.kinematics import canonical_fk, forward_kinematics, interpolate, inverse_kinematics
from reslgan.mocap.motion import Motion
from reslgan.mocap.retarget import END, Retargeted, RetargetError, SourceRig
from reslgan.mocap.rotations import (
    matrix_to_quat,
    positive_w,
    quat_inverse,
    quat_multiply,
    quat_to_euler,
    quat_to_matrix,
)
from reslgan.mocap.skeleton import CANONICAL, CANONICAL_NAMES

_HIP_JOINTS = (CANONICAL.index("LeftUpLeg"), CANONICAL.index("RightUpLeg"))


@dataclass(frozen=True, eq=False)
class RigRoles:
    """What each joint of a source rig does on the way back (see the module docstring).

    ``drivers[j]``: the canonical joint whose world rotation change source joint j takes, -1 where j keeps its
    local rotation; ``mapped``: canonical joint -> source joint (or '<joint>/end'); ``shared``: driven joints the
    map does not name -> the canonical joint they share; ``kept``: joints whose local rotation is the input's;
    ``mover``: the joint whose translation carries the path; ``hips``: the source joints of the canonical hips.
    """

    drivers: np.ndarray
    mapped: dict[str, str]
    shared: dict[str, str]
    kept: tuple[str, ...]
    mover: int
    hips: tuple[int, int]


def rig_roles(motion: Motion, joint_map: dict[str, str]) -> RigRoles:
    """Each source joint's role for ``joint_map`` (bound to ``motion``'s names, as ``retarget`` binds it)."""
    skeleton = motion.skeleton
    named: dict[int, int] = {}  # source joint -> canonical joint (the one highest in the canonical tree)
    for c, canon in enumerate(CANONICAL_NAMES):
        value = joint_map[canon]
        if not value.endswith(END):
            named.setdefault(skeleton.index(value), c)
    marks = {skeleton.index(v.removesuffix(END)) for v in joint_map.values()}
    has_mapped_below = np.zeros(len(skeleton), dtype=bool)
    for j in range(len(skeleton) - 1, 0, -1):  # BVH order: children after parents
        if j in marks or has_mapped_below[j]:
            has_mapped_below[skeleton.parents[j]] = True
    leaves = {c for c in range(len(CANONICAL)) if not CANONICAL.children(c)}
    drivers = np.full(len(skeleton), -1, dtype=np.int64)
    for j in range(len(skeleton)):
        parent = int(skeleton.parents[j])
        if j in named:
            drivers[j] = -1 if named[j] in leaves else named[j]
        elif parent >= 0 and has_mapped_below[j] and drivers[parent] >= 0:
            drivers[j] = drivers[parent]  # on the bone of its nearest mapped ancestor: a collapsed chain
    hips = skeleton.index(joint_map["Hips"])
    mover = hips
    while mover >= 0 and not any(c.endswith("position") for c in motion.channels[mover]):
        mover = int(skeleton.parents[mover])
    if mover < 0:
        raise RetargetError(f"{motion.source or '<motion>'}: no joint at or above {skeleton.names[hips]!r} has "
                            "position channels, so the path cannot be written back")  # fmt: skip
    shared = {skeleton.names[j]: CANONICAL_NAMES[int(drivers[j])] for j in range(len(skeleton))
              if drivers[j] >= 0 and j not in named}  # fmt: skip
    kept = tuple(skeleton.names[j] for j in range(len(skeleton)) if drivers[j] < 0)
    return RigRoles(drivers, dict(joint_map), shared, kept, mover,
                    (skeleton.index(joint_map["LeftUpLeg"]), skeleton.index(joint_map["RightUpLeg"])))  # fmt: skip


def on_own_rig(
    target: Retargeted, quats: np.ndarray, root: np.ndarray, canonical_input: np.ndarray, fps: float, *,
    factor: float = 1.0, out_fps: float | None = None,
) -> Motion:  # fmt: skip
    """A canonical motion (local ``quats`` (T, 21, 4), ``root`` (T, 3), at ``fps``) on the rig ``target`` was
    read from, given the canonical input it was made from (T, 21, 3: ``target.positions`` as played, i.e.
    time-warped by ``factor`` for ``--pace``). ``out_fps``: the output's frame rate (default the input's frame
    time)."""
    rig = _rig_of(target)
    source = rig.motion
    rate = float(out_fps or rig.rate)
    same_frames = factor == 1.0 and out_fps is None
    n = source.n_frames if same_frames else int(np.floor((len(quats) - 1) / fps * rate + 1e-6)) + 1
    times = np.arange(n) / rate
    if same_frames:
        src_quats, src_trans = source.rotations(), source.translations
    else:  # the input's pose at the time each output frame shows (warped by the pace)
        src_quats, src_trans = interpolate(source.rotations(), source.translations, times * factor * rig.rate)
    change, out_positions = _changes(quats, root, canonical_input)
    change, out_positions = interpolate(change, out_positions, times * fps)  # at the output's frames
    local, translations, driven = _transfer(target, src_quats, src_trans, change, out_positions)
    if same_frames:  # the kept joints hold the input's own Euler values, exactly
        return _as_motion(source, local, translations, float(source.fps), np.array(source.euler), driven)
    return _as_motion(source, local, translations, float(out_fps or source.fps))


def frames_on_own_rig(target: Retargeted, index: np.ndarray, quats: np.ndarray, root: np.ndarray, fps: float) -> Motion:
    """Canonical output frames ``index`` (N,) of ``target.positions`` (local ``quats`` (N, 21, 4), ``root``
    (N, 3), at the model's ``fps``) on the rig ``target`` was read from: a clip of those frames, each as
    ``on_own_rig`` writes it, for frames that come one at a time (``streaming.stream_on_own_rig``)."""
    rig = _rig_of(target)
    index = np.asarray(index, dtype=np.int64)
    src_quats, src_trans = interpolate(rig.motion.rotations(), rig.motion.translations, index / fps * rig.rate)
    change, out_positions = _changes(quats, root, target.positions[index])
    local, translations, _ = _transfer(target, src_quats, src_trans, change, out_positions)
    return _as_motion(rig.motion, local, translations, fps)


def _rig_of(target: Retargeted) -> SourceRig:
    if target.rig is None:
        raise ValueError("this clip was not read from a BVH rig (no source motion to write back onto)")
    return target.rig


def _changes(quats: np.ndarray, root: np.ndarray, canonical_input: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per frame, each canonical joint's world rotation change from the input (both through the one IK) (T, 21, 4),
    and the output's canonical positions (T, 21, 3)."""
    out_positions, out_global = canonical_fk(np.asarray(quats, np.float64), np.asarray(root, np.float64))
    in_quats, in_root = inverse_kinematics(np.asarray(canonical_input, np.float64))
    in_global = canonical_fk(in_quats, in_root)[1]
    return quat_multiply(out_global, quat_inverse(in_global)), out_positions


def _transfer(target: Retargeted, src_quats: np.ndarray, src_trans: np.ndarray, change: np.ndarray,
              out_positions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """The rig's local rotations (T, J, 4) and translations (T, J, 3) for its input frames ``src_quats`` /
    ``src_trans``, given the canonical world rotation changes and output positions at the same frames; and
    which joints were driven (J,) (the others keep their local rotations)."""
    rig = target.rig
    roles = rig_roles(rig.motion, rig.joint_map)
    to_rig = matrix_to_quat(rig.up.T)[None, None]  # canonical world -> the rig's (Y up -> the rig's up axis)
    change = quat_multiply(quat_multiply(to_rig, change), quat_inverse(to_rig))
    change = positive_w(change)
    skeleton = rig.motion.skeleton
    src_global = forward_kinematics(skeleton, src_quats, src_trans)[1]  # rotations: the root's offset is no matter
    new_global = np.empty_like(src_global)
    for j in range(len(skeleton)):
        parent, driver = int(skeleton.parents[j]), int(roles.drivers[j])
        if driver >= 0:
            new_global[:, j] = quat_multiply(change[:, driver], src_global[:, j])
        elif parent >= 0:
            new_global[:, j] = quat_multiply(new_global[:, parent], src_quats[:, j])
        else:
            new_global[:, j] = src_global[:, j]
    local = np.array(src_quats)
    driven = roles.drivers >= 0
    parents = np.maximum(skeleton.parents, 0)
    local[:, driven] = quat_multiply(quat_inverse(new_global[:, parents[driven]]), new_global[:, driven])
    if driven[0]:
        local[:, 0] = new_global[:, 0]

    # the path: the hip joints' midpoint where the canonical output has it, in the rig's units and axes
    translations = np.array(src_trans)
    translations[:, 0] += rig.root_offset  # its position channels -> its position, as retarget read them
    positions, _ = forward_kinematics(skeleton, local, translations)
    translations[:, 0] -= rig.root_offset
    hips_at = 0.5 * (out_positions[:, _HIP_JOINTS[0]] + out_positions[:, _HIP_JOINTS[1]]) @ rig.up / target.scale
    shift = hips_at - 0.5 * (positions[:, roles.hips[0]] + positions[:, roles.hips[1]])
    mover_parent = int(skeleton.parents[roles.mover])
    if mover_parent >= 0:
        shift = np.einsum("tba,tb->ta", quat_to_matrix(new_global[:, mover_parent]), shift)  # into its frame
    translations[:, roles.mover] += shift
    return local, translations, driven


def _as_motion(source: Motion, local: np.ndarray, translations: np.ndarray, fps: float,
               euler: np.ndarray | None = None, driven: np.ndarray | None = None) -> Motion:  # fmt: skip
    """A clip on ``source``'s rig, Euler angles in each joint's own order; given the input's own ``euler`` on the
    same frames, only the ``driven`` joints' angles are converted and the others keep the input's values."""
    out = np.zeros((len(local), len(source.skeleton), 3)) if euler is None else euler
    for order in set(source.rotation_orders):
        cols = [j for j, o in enumerate(source.rotation_orders) if o == order and (driven is None or driven[j])]
        if cols:
            out[:, cols] = quat_to_euler(local[:, cols], order)
    return Motion(source.skeleton, source.channels, source.rotation_orders, out, translations, fps, source.source,
                  dict(source.meta))  # fmt: skip
