"""Forward and inverse kinematics, and frame-rate resampling, vectorised over frames.

Quaternions are scalar-last (scipy's ``xyzw``). Joint loops are fine (at most ~100 joints); every
per-joint step works on all frames at once. ``inverse_kinematics`` is the one fit of joint
positions onto the canonical skeleton: retargeting uses it, and ``positions_to_motion`` (BVH export
of anything the pipeline makes) wraps it, so both give the same bone lengths and rotations.
"""

from __future__ import annotations

import numpy as np

from reslgan.motion import Motion, from_quaternions
from reslgan.skeleton import CANONICAL, Skeleton

_EPS = 1e-9

# Canonical joints that define the root (hips) frame: across = LeftUpLeg - RightUpLeg, up = Hips -> Spine.
_LEFT_UP_LEG, _RIGHT_UP_LEG, _SPINE = (CANONICAL.index(n) for n in ("LeftUpLeg", "RightUpLeg", "Spine"))


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of scalar-last quaternions, broadcast over leading axes."""
    ax, ay, az, aw = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bx, by, bz, bw = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def quat_to_matrix(quats: np.ndarray) -> np.ndarray:
    """(..., 4) scalar-last quaternions -> (..., 3, 3) rotation matrices (quaternions are normalised)."""
    q = quats / np.linalg.norm(quats, axis=-1, keepdims=True)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    xx, yy, zz, xy, xz, yz, wx, wy, wz = x * x, y * y, z * z, x * y, x * z, y * z, w * x, w * y, w * z
    m = np.stack(
        [
            1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy),
            2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx),
            2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy),
        ],
        axis=-1,
    )  # fmt: skip
    return m.reshape(*q.shape[:-1], 3, 3)


def matrix_to_quat(mats: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices -> (..., 4) scalar-last quaternions with w >= 0 (Shepperd's method)."""
    m = np.asarray(mats, dtype=np.float64)
    shape = m.shape[:-2]
    m = m.reshape(-1, 3, 3)
    m00, m11, m22 = m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]
    # Pick, per matrix, the largest of 4w^2, 4x^2, 4y^2, 4z^2 to divide by (numerically stable).
    cand = np.stack([1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22, 1 + m00 + m11 + m22], axis=-1)
    best = np.argmax(cand, axis=-1)
    q = np.empty((len(m), 4))
    for k in range(4):
        sel = best == k
        if not np.any(sel):
            continue
        a = m[sel]
        r = np.sqrt(np.maximum(cand[sel, k], 1e-300))  # 2|q_k|; the others come out as 2 q_i (normalised below)
        d = {
            0: (r, (a[:, 0, 1] + a[:, 1, 0]) / r, (a[:, 0, 2] + a[:, 2, 0]) / r, (a[:, 2, 1] - a[:, 1, 2]) / r),
            1: ((a[:, 0, 1] + a[:, 1, 0]) / r, r, (a[:, 1, 2] + a[:, 2, 1]) / r, (a[:, 0, 2] - a[:, 2, 0]) / r),
            2: ((a[:, 0, 2] + a[:, 2, 0]) / r, (a[:, 1, 2] + a[:, 2, 1]) / r, r, (a[:, 1, 0] - a[:, 0, 1]) / r),
            3: ((a[:, 2, 1] - a[:, 1, 2]) / r, (a[:, 0, 2] - a[:, 2, 0]) / r, (a[:, 1, 0] - a[:, 0, 1]) / r, r),
        }[k]
        q[sel] = np.stack(d, axis=-1)
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    q = np.where(q[:, 3:] < 0, -q, q)
    return q.reshape(*shape, 4)


_AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}


def euler_to_quat(euler_deg: np.ndarray, order: str) -> np.ndarray:
    """(..., 3) intrinsic Euler angles in degrees (BVH channel order, e.g. "ZYX") -> (..., 4) quaternions.

    Same result as scipy's ``Rotation.from_euler(order.upper(), ..., degrees=True)``, several times
    faster: three elementary quaternions and two products.
    """
    half = np.radians(np.asarray(euler_deg, dtype=np.float64)) * 0.5
    out = None
    for k, axis in enumerate(order.upper()):
        q = np.zeros(half.shape[:-1] + (4,))
        q[..., _AXIS_INDEX[axis]] = np.sin(half[..., k])
        q[..., 3] = np.cos(half[..., k])
        out = q if out is None else quat_multiply(out, q)
    return out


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


def slerp(q0: np.ndarray, q1: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Spherical interpolation of quaternions, shortest arc; ``alpha`` broadcasts against ``q0[..., 0]``."""
    alpha = np.asarray(alpha, dtype=np.float64)[..., None]
    dot = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(dot < 0, -q1, q1)
    dot = np.abs(dot).clip(max=1.0)
    theta = np.arccos(dot)
    sin_theta = np.sin(theta)
    small = sin_theta < 1e-6
    safe = np.where(small, 1.0, sin_theta)
    w0 = np.where(small, 1.0 - alpha, np.sin((1.0 - alpha) * theta) / safe)
    w1 = np.where(small, alpha, np.sin(alpha * theta) / safe)
    out = w0 * q0 + w1 * q1
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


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


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis (np.cross is several times slower on small arrays)."""
    return np.stack(
        [
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ],
        axis=-1,
    )


def _normalise(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors and a mask of the ones that were long enough to normalise (others become 0)."""
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    ok = norm[..., 0] > _EPS
    return np.where(ok[..., None], v / np.where(ok[..., None], norm, 1.0), 0.0), ok


def _swing(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Minimal rotation matrices (T, 3, 3) taking unit vectors a onto b; identity where either is zero.

    Rodrigues for unit vectors: R = (a.b) I + [a x b]_x + (a x b)(a x b)^T / (1 + a.b); a half turn
    about an axis perpendicular to a when b = -a.
    """
    v = _cross(a, b)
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
        n = _normalise(_cross(aa, helper))[0]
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
    parents = CANONICAL.parents
    n = len(CANONICAL)
    children = [CANONICAL.children(k) for k in range(n)]
    identity = np.broadcast_to(np.eye(3), (t, 3, 3))
    global_m = np.empty((t, n, 3, 3))
    local_m = np.empty((t, n, 3, 3))

    # Root: the hips frame from the target versus the same frame in the rest pose.
    across_t = positions[:, _LEFT_UP_LEG] - positions[:, _RIGHT_UP_LEG]
    up_t = positions[:, _SPINE] - positions[:, 0]
    frame_t, ok = _two_vector_frame(across_t, up_t)
    frame_r, _ = _two_vector_frame((offsets[_LEFT_UP_LEG] - offsets[_RIGHT_UP_LEG])[None], offsets[_SPINE][None])
    root = frame_t @ frame_r[0].T
    if not np.all(ok):  # degenerate hips: best fit of all root children, else identity
        rest_dirs = _normalise(offsets[children[0]])[0]
        dirs = _normalise(positions[:, children[0]] - positions[:, :1])[0]
        root[~ok] = _best_rotation(rest_dirs, dirs[~ok], identity[~ok])
    global_m[:, 0] = local_m[:, 0] = root

    for k in range(1, n):
        parent_m = global_m[:, parents[k]]
        kids = children[k]
        if not kids:
            g = parent_m
        elif len(kids) == 1:
            c = kids[0]
            current = parent_m @ (offsets[c] / np.linalg.norm(offsets[c]))
            target = _normalise(positions[:, c] - positions[:, k])[0]
            g = _swing(current, target) @ parent_m
        else:
            rest_dirs = _normalise(offsets[kids])[0]
            dirs = _normalise(positions[:, kids] - positions[:, k : k + 1])[0]
            g = _best_rotation(rest_dirs, dirs, parent_m)
        global_m[:, k] = g
        local_m[:, k] = np.swapaxes(parent_m, -1, -2) @ g
    return matrix_to_quat(local_m), positions[:, 0].copy()


def _two_vector_frame(primary: np.ndarray, secondary: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Right-handed frames (T, 3, 3) with columns x = primary, y = secondary orthogonalised, z = x × y.

    Also returns a mask of frames where both vectors were usable (others are identity).
    """
    x, ok_x = _normalise(primary)
    y, ok_y = _normalise(secondary - np.sum(secondary * x, axis=-1, keepdims=True) * x)
    z = _cross(x, y)
    ok = ok_x & ok_y
    frame = np.stack([x, y, z], axis=-1)
    frame[~ok] = np.eye(3)
    return frame, ok


def positions_to_motion(positions: np.ndarray, fps: float, source: str = "") -> Motion:
    """A ``CANONICAL`` clip (Euler ZYX) whose FK reproduces the positions' bone directions (see IK)."""
    quats, root = inverse_kinematics(positions)
    return from_quaternions(CANONICAL, quats, root, fps, order="ZYX", source=source)
