"""Forward and inverse kinematics, and frame-rate resampling, vectorised over frames.

Quaternions are scalar-last (scipy's ``xyzw``); their arithmetic lives in ``reslgan.mocap.rotations``.
Joint loops are fine (at most ~100 joints); every per-joint step works on all frames at once.
``inverse_kinematics`` is the one fit of joint positions onto the canonical skeleton: retargeting
uses it, and ``positions_to_motion`` (BVH export of anything the pipeline makes) wraps it, so both
give the same bone lengths and rotations.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace

import numpy as np

from reslgan.mocap.motion import Motion, from_quaternions
from reslgan.mocap.rotations import (
    IDENTITY,
    cross,
    matrix_to_quat,
    normalise,
    quat_multiply,
    quat_to_matrix,
    slerp,
    two_vector_frame,
)
from reslgan.mocap.skeleton import CANONICAL, Skeleton

# Canonical joints that define the root (hips) frame: across = LeftUpLeg - RightUpLeg, up = Hips -> Spine.
_LEFT_UP_LEG, _RIGHT_UP_LEG, _SPINE = (CANONICAL.index(n) for n in ("LeftUpLeg", "RightUpLeg", "Spine"))


def forward_kinematics(
    skeleton: Skeleton, quats: np.ndarray, translations: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World positions and rotations of every joint from local rotations and translations.

    quats: (T, J, 4) local rotations; translations: (T, J, 3) local translations (the root's is its
    world position). Returns positions (T, J, 3) and global quaternions (T, J, 4):
    ``rot_j = rot_parent * local_j``, ``pos_j = pos_parent + rot_parent.apply(translation_j)``.
    """
    quats = np.asarray(quats, dtype=np.float64)
    translations = np.asarray(translations, dtype=np.float64)
    t, j = quats.shape[:2]
    if quats.shape != (t, j, 4) or translations.shape != (t, j, 3) or j != len(skeleton):
        raise ValueError(
            f"need quats (T, {len(skeleton)}, 4) and translations (T, {len(skeleton)}, 3), "
            f"got {quats.shape} and {translations.shape}"
        )
    quats = quats / np.sqrt(np.add.reduce(quats * quats, axis=-1))[..., None]
    global_q = np.empty_like(quats)
    positions = np.empty_like(translations)
    roots = skeleton.parents < 0
    global_q[:, roots] = quats[:, roots]
    positions[:, roots] = translations[:, roots]
    # Level by level (every joint of one depth in one call): a 31- to 101-joint source skeleton has ~10 levels.
    levels = _levels(tuple(int(p) for p in skeleton.parents))
    for joints, parents in levels:
        global_q[:, joints] = quat_multiply(global_q[:, parents], quats[:, joints])
    # Positions need each parent's global matrix; convert all at once, then accumulate down the tree.
    mats = quat_to_matrix(global_q)
    for joints, parents in levels:
        positions[:, joints] = positions[:, parents] + (mats[:, parents] @ translations[:, joints, :, None])[..., 0]
    return positions, global_q


def canonical_fk(quats: np.ndarray, root: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``forward_kinematics`` on ``CANONICAL`` of local rotations (T, 21, 4) and root positions (T, 3): its bones'
    own rest offsets below the root. Returns positions (T, 21, 3) and global quaternions (T, 21, 4)."""
    translations = np.broadcast_to(CANONICAL.offsets, (*np.shape(quats)[:2], 3)).copy()
    translations[:, 0] = root
    return forward_kinematics(CANONICAL, quats, translations)


@functools.lru_cache(maxsize=64)
def _levels(parents: tuple[int, ...]) -> list[tuple[np.ndarray, np.ndarray]]:
    """(joints, their parents) per tree depth below the roots, for FK level by level."""
    depth = [0] * len(parents)
    for k, p in enumerate(parents):  # BVH order: a parent comes before its children
        depth[k] = depth[p] + 1 if p >= 0 else 0
    out = []
    for d in range(1, max(depth, default=0) + 1):
        joints = np.array([k for k in range(len(parents)) if depth[k] == d], dtype=np.int64)
        out.append((joints, np.array([parents[k] for k in joints], dtype=np.int64)))
    return out


def motion_positions(motion: Motion) -> np.ndarray:
    """World joint positions (T, J, 3) of a clip, in the clip's units."""
    return forward_kinematics(motion.skeleton, motion.rotations(), motion.translations)[0]


def end_site_positions(skeleton: Skeleton, positions: np.ndarray, global_quats: np.ndarray) -> dict[int, np.ndarray]:
    """World positions (T, 3) of each joint's BVH End Site, keyed by the joint index, from an FK result."""
    out = {}
    for k, offset in skeleton.end_sites.items():
        out[k] = positions[:, k] + np.einsum("tab,b->ta", quat_to_matrix(global_quats[:, k]), offset)
    return out


def _sample_times(n_in: int, fps_in: float, fps_out: float) -> np.ndarray:
    """Output frame times k / fps_out that lie within the input's duration (n_in - 1) / fps_in."""
    if n_in < 1:
        raise ValueError("cannot resample an empty clip")
    duration = (n_in - 1) / fps_in
    n_out = int(np.floor(duration * fps_out + 1e-6)) + 1
    return np.arange(n_out) / fps_out


def resample(
    quats: np.ndarray, root_positions: np.ndarray, fps_in: float, fps_out: float
) -> tuple[np.ndarray, np.ndarray]:
    """Resample a clip to ``fps_out``: slerp for rotations (T, J, 4), linear for positions.

    ``root_positions`` may be (T, 3) or any (T, ...) array (e.g. every joint's translations); it is
    interpolated linearly. Output frames sit at times k / fps_out within the input's duration.
    """
    quats = np.asarray(quats, dtype=np.float64)
    root_positions = np.asarray(root_positions, dtype=np.float64)
    n = quats.shape[0]
    if root_positions.shape[0] != n:
        raise ValueError(f"quats have {n} frames but positions {root_positions.shape[0]}")
    if not (fps_in > 0 and fps_out > 0):
        raise ValueError(f"frame rates must be positive, got {fps_in} -> {fps_out}")
    if abs(fps_in - fps_out) < 1e-9 * fps_out:
        return quats.copy(), root_positions.copy()
    return interpolate(quats, root_positions, _sample_times(n, fps_in, fps_out) * fps_in)


def interpolate(quats: np.ndarray, values: np.ndarray, at: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotations (T, J, 4) by slerp and ``values`` (T, ...) linearly at fractional frames ``at`` (clamped to the
    clip): a clip sampled at any times, e.g. the frames of another frame rate."""
    n = quats.shape[0]
    at = np.clip(np.asarray(at, dtype=np.float64), 0.0, n - 1)
    i0 = np.minimum(np.floor(at + 1e-9).astype(np.int64), n - 1)
    i1 = np.minimum(i0 + 1, n - 1)
    alpha = np.clip(at - i0, 0.0, 1.0)
    q = slerp(quats[i0], quats[i1], alpha.reshape(-1, *([1] * (quats.ndim - 2))))
    a = alpha.reshape(-1, *([1] * (values.ndim - 1)))
    return q, (1.0 - a) * values[i0] + a * values[i1]


def _swing(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Minimal rotation matrices (..., 3, 3) taking unit vectors a onto b; identity where either is zero.

    Rodrigues for unit vectors: R = (a.b) I + [a x b]_x + (a x b)(a x b)^T / (1 + a.b); a half turn
    about an axis perpendicular to a when b = -a.
    """
    return _swing_matrix(_swing_quat(a, b))


def _swing_quat(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The swing of a onto b (each unit or exactly zero) as an unnormalised quaternion (a x b, 1 + a.b),
    |q|^2 = 2 (1 + a.b): identity (0, 0, 0, 1) where either is zero (no test needed), a half turn about an axis
    perpendicular to a where b = -a."""
    q = np.empty((*np.broadcast_shapes(a.shape, b.shape)[:-1], 4))
    q[..., :3] = cross(a, b)
    q[..., 3] = 1.0 + (a * b) @ _ONES3
    return _half_turns(a, q)


def _half_turns(a: np.ndarray, q: np.ndarray) -> np.ndarray:
    """``q`` with its opposite-vector swings (w below ``_ANTI``) set to a half turn about an axis perpendicular
    to ``a``: any such axis is a minimal rotation, this one is picked the same way every time."""
    anti = q[..., 3] < _ANTI
    if anti.any():
        aa = np.broadcast_to(a, q[..., :3].shape)[anti]
        helper = np.where(np.abs(aa[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
        axis, ok = normalise(cross(aa, helper))
        q[anti] = np.where(ok[:, None], np.concatenate([axis, np.zeros((len(axis), 1))], axis=1), [0.0, 0.0, 0.0, 1.0])
    return q


def _swing_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of quaternions (..., 4) of any nonzero length (few numpy calls)."""
    s = 2.0 / ((q * q) @ _ONES4)
    outer = (s[..., None, None] * q[..., :, None]) * q[..., None, :]  # 2 q q^T / |q|^2, (..., 4, 4)
    flat = outer.reshape(*q.shape[:-1], 16)
    return (flat @ _QUAT_TO_MATRIX + _EYE.reshape(9)).reshape(*q.shape[:-1], 3, 3)


def _best_rotation(rest: np.ndarray, target: np.ndarray, prior: np.ndarray) -> np.ndarray:
    """Kabsch: rotations R (T, 3, 3) with R @ rest[c] closest to target[:, c] (unit vectors, zeros ignored).

    A tiny pull towards ``prior`` (T, 3, 3) makes under-determined frames (fewer than two usable
    directions) fall back to it instead of an arbitrary rotation; it moves exact fits by ~1e-12.
    """
    m = np.einsum("tca,cb->tab", target, rest) + 1e-9 * prior
    u, _, vt = np.linalg.svd(m)
    d = np.sign(np.linalg.det(u @ vt))
    d = np.where(d == 0, 1.0, d)
    u[:, :, 2] *= d[:, None]
    return u @ vt


def inverse_kinematics(positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Local rotations on ``CANONICAL`` whose FK copies the bone directions of target joint positions.

    positions: (T, 21, 3) metres in canonical joint order. The root rotation is the hips frame (across
    LeftUpLeg - RightUpLeg exact, up Hips -> Spine orthogonalised onto it); a joint with one child
    gets the minimal (swing) rotation onto the child's target direction; a joint with several
    children (Spine1) gets the best-fit (Kabsch) rotation. Leaves get identity. FK of the result has
    exactly canonical bone lengths. Degenerate input (zero-length or antiparallel bones) gives
    identity-like fallbacks, never NaN. Returns quats (T, 21, 4) and root positions (T, 3).

    Every bone direction is taken and normalised in one step before the tree is walked level by level
    (6 levels, each a few numpy calls on all its joints and frames): one frame costs ~0.9 ms, not 1.9.
    """
    positions = np.asarray(positions, dtype=np.float64)
    if positions.ndim != 3 or positions.shape[1:] != (len(CANONICAL), 3):
        raise ValueError(f"positions must be (T, {len(CANONICAL)}, 3), got {positions.shape}")
    if not np.all(np.isfinite(positions)):
        raise ValueError("positions contain NaN or infinity")
    t = positions.shape[0]

    # Root: the hips frame from the target versus the same frame in the rest pose.
    across_t = positions[:, _LEFT_UP_LEG] - positions[:, _RIGHT_UP_LEG]
    up_t = positions[:, _SPINE] - positions[:, 0]
    frame_t, ok = two_vector_frame(across_t, up_t)
    root = frame_t @ _REST_HIPS_FRAME_T
    if not np.all(ok):  # degenerate hips: best fit of all root children, else identity
        kids = CANONICAL.children(0)
        rest_dirs = normalise(CANONICAL.offsets[kids])[0]
        dirs = normalise(positions[:, kids] - positions[:, :1])[0]
        root[~ok] = _best_rotation(rest_dirs, dirs[~ok], np.broadcast_to(np.eye(3), (t, 3, 3))[~ok])

    # The tree level by level, each level's joints contiguous (singles, then several-children, then leaves):
    # a single-child joint's local rotation is the swing of its child's rest direction onto the target bone
    # seen from its parent (G_p^T d), the same rotation as swinging in the world frame, found as a quaternion
    # from one product with a constant map per joint. Every bone of those is taken and normalised at once.
    bones = normalise(positions[:, _SWING_CHILD] - positions[:, _SWING_JOINT])[0]
    local: list[np.ndarray | None] = [None]  # the root's and Kabsch joints' come from one matrix_to_quat at the end
    solved = [root]
    world = root[:, None]  # the previous level's world rotations, (T, J, 3, 3)
    for step in _IK_STEPS:
        if not step.n_single and not step.multi:  # only leaves: identity, and no deeper joint needs them
            local.append(np.broadcast_to(IDENTITY, (t, len(step.joints), 4)))
            continue
        parent_m = np.take(world, step.parent_rows, axis=1)
        world = np.empty_like(parent_m) if step.feeds_next else world  # the hands' world rotations go unused
        n = step.n_single
        if n:
            seen = bones[:, step.bones, None, :] @ parent_m[:, :n]  # (G_p^T d)^T, (T, J, 1, 3)
            q = (seen @ step.swing_map)[..., 0, :]  # (a x b, a.b)
            q[..., 3] += 1.0
            q = _half_turns(step.rest, q)
            if step.feeds_next:
                world[:, :n] = parent_m[:, :n] @ _swing_matrix(q)
            local.append(q / np.sqrt((q * q) @ _ONES4)[..., None])
        for row, (k, kids) in enumerate(step.multi, start=n):
            dirs = normalise(positions[:, kids] - positions[:, k : k + 1])[0]
            solved_world = _best_rotation(_REST_DIRS[kids], dirs, parent_m[:, row])
            if step.feeds_next:
                world[:, row] = solved_world
            solved.append(np.swapaxes(parent_m[:, row], -1, -2) @ solved_world)
            local.append(None)
        leaves = n + len(step.multi)
        if leaves < len(step.joints):
            if step.feeds_next:
                world[:, leaves:] = parent_m[:, leaves:]
            local.append(np.broadcast_to(IDENTITY, (t, len(step.joints) - leaves, 4)))
    quats = iter(matrix_to_quat(np.stack(solved, axis=1)).transpose(1, 0, 2)[:, :, None])
    local = [next(quats) if q is None else q for q in local]
    return np.concatenate(local, axis=1)[:, _FROM_LEVEL_ORDER], positions[:, 0].copy()


def refit_chain(quats: np.ndarray, root: np.ndarray, positions: np.ndarray, joints: list[int]) -> np.ndarray:
    """Local rotations (T, 21, 4) of an IK solution with only ``joints`` re-solved onto new target ``positions``.

    ``joints`` are single-child joints listed parents first (a leg: UpLeg, Leg, Foot); each gets the swing
    rotation ``inverse_kinematics`` would give it for these positions, every other joint keeps its rotation.
    Why: after the foot fix moves only the legs, this is the full IK's answer for the legs (to ~1e-15) at a
    fraction of its cost, so every output is projected once.
    """
    quats = np.array(quats, dtype=np.float64)
    global_m = quat_to_matrix(canonical_fk(quats, root)[1])
    t = len(quats)
    for j in joints:
        (child,) = CANONICAL.children(j)
        parent_m = global_m[:, CANONICAL.parents[j]]
        current = parent_m @ _REST_DIRS[child]
        target = normalise(positions[:, child] - positions[:, j])[0]
        global_m[:, j] = _swing(current.reshape(t, 3), target) @ parent_m
        quats[:, j] = matrix_to_quat(np.swapaxes(parent_m, -1, -2) @ global_m[:, j])
    return quats


@dataclass(frozen=True)
class _IKStep:
    """One tree depth of the IK: its joints in level order (single-child, several-children, leaves), each
    one's parent's row in the previous level, and for the single-child joints their children's rest
    directions (J, 3), rows in ``_SWING_CHILD`` and swing maps (J, 3, 4): b -> (a x b, a.b) for rest a."""

    joints: list[int]
    parent_rows: np.ndarray
    n_single: int
    rest: np.ndarray
    bones: slice
    swing_map: np.ndarray
    multi: list[tuple[int, list[int]]]
    feeds_next: bool = True  # a deeper level swings from these joints' world rotations


def _ik_steps() -> tuple[list[_IKStep], np.ndarray, np.ndarray, np.ndarray]:
    """The IK's levels, the (joint, child) pairs of its swings in level order, and the permutation from
    level order back to canonical order."""
    depth = np.zeros(len(CANONICAL), dtype=np.int64)
    for k in range(1, len(CANONICAL)):
        depth[k] = depth[CANONICAL.parents[k]] + 1
    steps, swing_joint, swing_child, previous, order = [], [], [], [0], [0]
    for d in range(1, int(depth.max()) + 1):
        at = [k for k in range(len(CANONICAL)) if depth[k] == d]
        kids = {k: CANONICAL.children(k) for k in at}
        single = [k for k in at if len(kids[k]) == 1]
        multi = [k for k in at if len(kids[k]) > 1]
        joints = single + multi + [k for k in at if not kids[k]]
        rest = _REST_DIRS[[kids[k][0] for k in single]].reshape(-1, 3)
        swing_map = np.zeros((len(single), 3, 4))
        for j, a in enumerate(rest):  # a x b = [a]_x b, so the row vector b maps by [a]_x^T
            swing_map[j, :, :3] = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]]).T
            swing_map[j, :, 3] = a
        steps.append(_IKStep(joints, np.array([previous.index(CANONICAL.parents[k]) for k in joints]), len(single),
                             rest, slice(len(swing_joint), len(swing_joint) + len(single)), swing_map,
                             [(k, kids[k]) for k in multi]))  # fmt: skip
        swing_joint += single
        swing_child += [kids[k][0] for k in single]
        previous = joints
        order += joints
    steps = [replace(step, feeds_next=deeper is not None and bool(deeper.n_single or deeper.multi))
             for step, deeper in zip(steps, [*steps[1:], None], strict=True)]  # fmt: skip
    return steps, np.array(swing_joint), np.array(swing_child), np.argsort(order)


#: Unit rest direction of each joint's bone (from its parent), canonical order; row 0 unused.
_REST_DIRS = CANONICAL.offsets / np.maximum(np.linalg.norm(CANONICAL.offsets, axis=-1, keepdims=True), 1e-12)
_IK_STEPS, _SWING_JOINT, _SWING_CHILD, _FROM_LEVEL_ORDER = _ik_steps()
_REST_HIPS_FRAME_T = two_vector_frame((CANONICAL.offsets[_LEFT_UP_LEG] - CANONICAL.offsets[_RIGHT_UP_LEG])[None],
                                      CANONICAL.offsets[_SPINE][None])[0][0].T  # fmt: skip


def _quat_to_matrix_map() -> np.ndarray:
    """(16, 9) map of 2 q q^T / |q|^2 (row-major 4x4, q = x, y, z, w) to R - I (row-major 3x3)."""
    terms = {(0, 0): "-yy -zz", (0, 1): "+xy -zw", (0, 2): "+xz +yw", (1, 0): "+xy +zw", (1, 1): "-xx -zz",
             (1, 2): "+yz -xw", (2, 0): "+xz -yw", (2, 1): "+yz +xw", (2, 2): "-xx -yy"}  # fmt: skip
    out = np.zeros((16, 9))
    for (r, c), products in terms.items():
        for p in products.split():
            out["xyzw".index(p[1]) * 4 + "xyzw".index(p[2]), 3 * r + c] += 1.0 if p[0] == "+" else -1.0
    return out


_QUAT_TO_MATRIX = _quat_to_matrix_map()
_EYE = np.eye(3)
_ONES3, _ONES4 = np.ones(3), np.ones(4)
#: 1 + a.b below this: a and b are (nearly) opposite, the swing is a half turn about a perpendicular axis.
_ANTI = 1e-9


def positions_to_motion(positions: np.ndarray, fps: float, source: str = "") -> Motion:
    """A ``CANONICAL`` clip (Euler ZYX) whose FK reproduces the positions' bone directions (see IK)."""
    quats, root = inverse_kinematics(positions)
    return from_quaternions(CANONICAL, quats, root, fps, order="ZYX", source=source)
