"""Forward and inverse kinematics, and frame-rate resampling, vectorised over frames.

Quaternions are scalar-last (scipy's ``xyzw``); their arithmetic lives in ``reslgan.rotations``.
Joint loops are fine (at most ~100 joints); every per-joint step works on all frames at once.
``inverse_kinematics`` is the one fit of joint positions onto the canonical skeleton: retargeting
uses it, and ``positions_to_motion`` (BVH export of anything the pipeline makes) wraps it, so both
give the same bone lengths and rotations.
"""

from __future__ import annotations

import numpy as np

from reslgan.motion import Motion, from_quaternions
from reslgan.rotations import cross, matrix_to_quat, normalise, quat_multiply, quat_to_matrix, slerp, two_vector_frame
from reslgan.skeleton import CANONICAL, Skeleton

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
    quats = quats / np.linalg.norm(quats, axis=-1, keepdims=True)
    global_q = np.empty_like(quats)
    positions = np.empty_like(translations)
    parents = skeleton.parents
    for k in range(j):
        p = parents[k]
        if p < 0:
            global_q[:, k] = quats[:, k]
            positions[:, k] = translations[:, k]
        else:
            global_q[:, k] = quat_multiply(global_q[:, p], quats[:, k])
    # Positions need each parent's global matrix; convert all at once, then accumulate down the tree.
    mats = quat_to_matrix(global_q)
    for k in range(1, j):
        p = parents[k]
        positions[:, k] = positions[:, p] + np.einsum("tab,tb->ta", mats[:, p], translations[:, k])
    return positions, global_q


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
    pos = _sample_times(n, fps_in, fps_out) * fps_in  # fractional input frame of each output frame
    i0 = np.minimum(np.floor(pos + 1e-9).astype(np.int64), n - 1)
    i1 = np.minimum(i0 + 1, n - 1)
    alpha = np.clip(pos - i0, 0.0, 1.0)
    q = slerp(quats[i0], quats[i1], alpha[:, None])
    a = alpha.reshape(-1, *([1] * (root_positions.ndim - 1)))
    r = (1.0 - a) * root_positions[i0] + a * root_positions[i1]
    return q, r


def _swing(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Minimal rotation matrices (T, 3, 3) taking unit vectors a onto b; identity where either is zero.

    Rodrigues for unit vectors: R = (a.b) I + [a x b]_x + (a x b)(a x b)^T / (1 + a.b); a half turn
    about an axis perpendicular to a when b = -a.
    """
    v = cross(a, b)
    c = np.einsum("ti,ti->t", a, b)
    denom = 1.0 + c
    ok = denom > 1e-9
    k = np.where(ok, 1.0 / np.where(ok, denom, 1.0), 0.0)
    r = k[:, None, None] * v[:, :, None] * v[:, None, :]
    r[:, [0, 1, 2], [0, 1, 2]] += c[:, None]
    r[:, 0, 1] -= v[:, 2]
    r[:, 0, 2] += v[:, 1]
    r[:, 1, 0] += v[:, 2]
    r[:, 1, 2] -= v[:, 0]
    r[:, 2, 0] -= v[:, 1]
    r[:, 2, 1] += v[:, 0]
    zero = (np.einsum("ti,ti->t", a, a) < 0.25) | (np.einsum("ti,ti->t", b, b) < 0.25)
    anti = ~ok & ~zero
    if np.any(anti):
        aa = a[anti]
        helper = np.where(np.abs(aa[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
        n = normalise(cross(aa, helper))[0]
        r[anti] = 2.0 * n[:, :, None] * n[:, None, :] - np.eye(3)
    r[zero] = np.eye(3)
    return r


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
    """
    positions = np.asarray(positions, dtype=np.float64)
    if positions.ndim != 3 or positions.shape[1:] != (len(CANONICAL), 3):
        raise ValueError(f"positions must be (T, {len(CANONICAL)}, 3), got {positions.shape}")
    if not np.all(np.isfinite(positions)):
        raise ValueError("positions contain NaN or infinity")
    t = positions.shape[0]
    offsets = CANONICAL.offsets
    global_m = np.empty((t, len(CANONICAL), 3, 3))
    local_m = np.empty((t, len(CANONICAL), 3, 3))

    # Root: the hips frame from the target versus the same frame in the rest pose.
    across_t = positions[:, _LEFT_UP_LEG] - positions[:, _RIGHT_UP_LEG]
    up_t = positions[:, _SPINE] - positions[:, 0]
    frame_t, ok = two_vector_frame(across_t, up_t)
    frame_r, _ = two_vector_frame((offsets[_LEFT_UP_LEG] - offsets[_RIGHT_UP_LEG])[None], offsets[_SPINE][None])
    root = frame_t @ frame_r[0].T
    if not np.all(ok):  # degenerate hips: best fit of all root children, else identity
        kids = CANONICAL.children(0)
        rest_dirs = normalise(offsets[kids])[0]
        dirs = normalise(positions[:, kids] - positions[:, :1])[0]
        root[~ok] = _best_rotation(rest_dirs, dirs[~ok], np.broadcast_to(np.eye(3), (t, 3, 3))[~ok])
    global_m[:, 0] = local_m[:, 0] = root

    # Then the tree level by level (all joints of one depth at once: ~7 vectorised steps instead of 20).
    for leaves, single, child, multi in _IK_LEVELS:
        if leaves:
            global_m[:, leaves] = global_m[:, CANONICAL.parents[leaves]]
        if single:
            parent_m = global_m[:, CANONICAL.parents[single]]  # (T, J, 3, 3)
            current = parent_m @ _REST_DIRS[child][:, :, None]
            target = normalise(positions[:, child] - positions[:, single])[0]
            swing = _swing(current[..., 0].reshape(-1, 3), target.reshape(-1, 3)).reshape(t, len(single), 3, 3)
            global_m[:, single] = swing @ parent_m
        for k in multi:
            kids = CANONICAL.children(k)
            dirs = normalise(positions[:, kids] - positions[:, k : k + 1])[0]
            global_m[:, k] = _best_rotation(_REST_DIRS[kids], dirs, global_m[:, CANONICAL.parents[k]])
    local_m[:, 1:] = np.swapaxes(global_m[:, CANONICAL.parents[1:]], -1, -2) @ global_m[:, 1:]
    return matrix_to_quat(local_m), positions[:, 0].copy()


def refit_chain(quats: np.ndarray, root: np.ndarray, positions: np.ndarray, joints: list[int]) -> np.ndarray:
    """Local rotations (T, 21, 4) of an IK solution with only ``joints`` re-solved onto new target ``positions``.

    ``joints`` are single-child joints listed parents first (a leg: UpLeg, Leg, Foot); each gets the swing
    rotation ``inverse_kinematics`` would give it for these positions, every other joint keeps its rotation.
    Why: after the foot fix moves only the legs, this is the full IK's answer for the legs (to ~1e-15) at a
    fraction of its cost, so every output is projected once.
    """
    quats = np.array(quats, dtype=np.float64)
    translations = np.broadcast_to(CANONICAL.offsets, (*quats.shape[:2], 3)).copy()
    translations[:, 0] = root
    global_m = quat_to_matrix(forward_kinematics(CANONICAL, quats, translations)[1])
    t = len(quats)
    for j in joints:
        (child,) = CANONICAL.children(j)
        parent_m = global_m[:, CANONICAL.parents[j]]
        current = parent_m @ _REST_DIRS[child]
        target = normalise(positions[:, child] - positions[:, j])[0]
        global_m[:, j] = _swing(current.reshape(t, 3), target) @ parent_m
        quats[:, j] = matrix_to_quat(np.swapaxes(parent_m, -1, -2) @ global_m[:, j])
    return quats


def _ik_levels() -> list[tuple[list[int], list[int], list[int], list[int]]]:
    """Per tree depth below the root: (leaves, single-child joints, their children, several-children joints)."""
    depth = np.zeros(len(CANONICAL), dtype=np.int64)
    for k in range(1, len(CANONICAL)):
        depth[k] = depth[CANONICAL.parents[k]] + 1
    levels = []
    for d in range(1, int(depth.max()) + 1):
        joints = [k for k in range(len(CANONICAL)) if depth[k] == d]
        kids = {k: CANONICAL.children(k) for k in joints}
        single = [k for k in joints if len(kids[k]) == 1]
        levels.append(([k for k in joints if not kids[k]], single, [kids[k][0] for k in single],
                       [k for k in joints if len(kids[k]) > 1]))  # fmt: skip
    return levels


_IK_LEVELS = _ik_levels()
#: Unit rest direction of each joint's bone (from its parent), canonical order; row 0 unused.
_REST_DIRS = CANONICAL.offsets / np.maximum(np.linalg.norm(CANONICAL.offsets, axis=-1, keepdims=True), 1e-12)


def positions_to_motion(positions: np.ndarray, fps: float, source: str = "") -> Motion:
    """A ``CANONICAL`` clip (Euler ZYX) whose FK reproduces the positions' bone directions (see IK)."""
    quats, root = inverse_kinematics(positions)
    return from_quaternions(CANONICAL, quats, root, fps, order="ZYX", source=source)
