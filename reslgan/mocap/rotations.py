"""Rotations as plain arrays, the one place reslgan converts and composes them.

Conventions: quaternions are (..., 4) **scalar-last** ``(x, y, z, w)`` (scipy's order), Hamilton
product, ``a * b`` applies ``b`` first; matrices are (..., 3, 3) acting on column vectors; Euler angles
are intrinsic, in degrees unless told, in an order of upper-case axis letters (``"ZYX"``: a BVH
``Zrotation Yrotation Xrotation`` joint, first letter outermost), like scipy's upper-case orders.

Why some of this is numpy and not scipy ``Rotation``: the retarget path calls these on a few hundred
frames per joint, where building a ``Rotation`` costs more than the arithmetic. Measured with scipy
1.17 on the 2-core sandbox (``bench/parse.py`` section 5 prints the numpy rows again), scipy's time
over ours at the path's shapes:

==============  ===============  =============  ===================================================
function        shape            scipy / numpy  so
==============  ===============  =============  ===================================================
quat_multiply   (600, 4)         8-11x          numpy (FK composes every joint with its parent)
slerp           (300, 22, 4)     27-30x         numpy (scipy's Slerp takes one joint at a time)
matrix_to_quat  (600, 21, 3, 3)  2.0-2.4x       numpy (the IK's output; also gives w >= 0)
euler_to_quat   (600, 22, 3)     1.3-1.4x       numpy (BVH channels; 5-8x against the flat (N, 3) call)
quat_to_matrix  (600, 22, 4)     ~0.3x          numpy all the same: the stylize path is numpy-only
quat_to_euler   (T, J, 4)        -              numpy (BVH export; tests compare with scipy)
==============  ===============  =============  ===================================================

Nothing here imports scipy: ``reslgan stylize`` runs where numpy is all there is (Blender's Python);
``tests/test_rotations.py`` holds every function equal to ``scipy.spatial.transform.Rotation``.

A "scipy everywhere" attempt fell to 13.5x ``bvhio.readAsHierarchy`` on read + retarget + features
(goal 20x); this split measures 22-25x, and read + FK of whole skeletons 39-53x (16-18x before,
when ``Motion.rotations`` called scipy's ``from_euler``).
"""

from __future__ import annotations

import numpy as np

#: The identity rotation as a scalar-last quaternion.
IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])

_AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}
_EPS = 1e-9


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` (apply ``b`` first), broadcast over leading axes."""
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


def quat_inverse(quats: np.ndarray) -> np.ndarray:
    """Inverse of unit quaternions (the conjugate)."""
    return quats * np.array([-1.0, -1.0, -1.0, 1.0])


def quat_apply(quats: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """Rotate vectors (..., 3) by unit quaternions (..., 4), broadcast: ``v + 2w (u x v) + u x (2 u x v)``."""
    u, w = quats[..., :3], quats[..., 3:]
    t = 2.0 * cross(u, vectors)
    return vectors + w * t + cross(u, t)


def quat_to_matrix(quats: np.ndarray) -> np.ndarray:
    """(..., 4) quaternions -> (..., 3, 3) rotation matrices (normalised first; zero or NaN give NaN)."""
    q = np.asarray(quats, dtype=np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    xx, yy, zz, xy, xz, yz, wx, wy, wz = x * x, y * y, z * z, x * y, x * z, y * z, w * x, w * y, w * z
    m = np.empty((*q.shape[:-1], 3, 3))
    m[..., 0, 0], m[..., 0, 1], m[..., 0, 2] = 1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy)
    m[..., 1, 0], m[..., 1, 1], m[..., 1, 2] = 2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx)
    m[..., 2, 0], m[..., 2, 1], m[..., 2, 2] = 2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy)
    return m


def matrix_to_quat(mats: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices -> (..., 4) quaternions with w >= 0 (Shepperd's method).

    The four candidate quaternions (each scaled by 4|q_k|) are the rows of one symmetric 4x4 matrix that
    is linear in the matrix entries, so all of them are one product; per matrix the row with the largest
    diagonal entry (4 q_k^2: the stable one to divide by) is kept and normalised. No per-branch masks:
    a stream converts one frame's joints per tick.
    """
    m = np.asarray(mats, dtype=np.float64)
    shape = m.shape[:-2]
    k = (m.reshape(-1, 9) @ _SHEPPERD + _SHEPPERD_ONE).reshape(-1, 4, 4)
    best = np.argmax(k.reshape(-1, 16)[:, ::5], axis=-1)  # the diagonal: 4x^2, 4y^2, 4z^2, 4w^2 (times 4)
    q = k[np.arange(len(k)), best]
    q /= np.sqrt(np.add.reduce(q * q, axis=-1))[:, None]
    return positive_w(q).reshape(*shape, 4)


def _shepperd() -> tuple[np.ndarray, np.ndarray]:
    """The (9, 16) map and constant of ``matrix_to_quat``'s 4x4 matrix (rows: candidates for x, y, z, w)."""
    rows = [  # (signed entries m_ab of each element; the diagonal also has +1)
        [[(1, 0, 0), (-1, 1, 1), (-1, 2, 2)], [(1, 0, 1), (1, 1, 0)], [(1, 0, 2), (1, 2, 0)], [(1, 2, 1), (-1, 1, 2)]],
        [[(1, 0, 1), (1, 1, 0)], [(-1, 0, 0), (1, 1, 1), (-1, 2, 2)], [(1, 1, 2), (1, 2, 1)], [(1, 0, 2), (-1, 2, 0)]],
        [[(1, 0, 2), (1, 2, 0)], [(1, 1, 2), (1, 2, 1)], [(-1, 0, 0), (-1, 1, 1), (1, 2, 2)], [(1, 1, 0), (-1, 0, 1)]],
        [[(1, 2, 1), (-1, 1, 2)], [(1, 0, 2), (-1, 2, 0)], [(1, 1, 0), (-1, 0, 1)], [(1, 0, 0), (1, 1, 1), (1, 2, 2)]],
    ]
    lin, one = np.zeros((9, 16)), np.zeros(16)
    for r, row in enumerate(rows):
        for c, terms in enumerate(row):
            for sign, a, b in terms:
                lin[3 * a + b, 4 * r + c] += sign
        one[5 * r] = 1.0
    return lin, one


_SHEPPERD, _SHEPPERD_ONE = _shepperd()


def euler_to_quat(angles: np.ndarray, order: str, degrees: bool = True) -> np.ndarray:
    """(..., len(order)) intrinsic Euler angles -> (..., 4) quaternions; ``order`` has 1-3 axis letters.

    Same rotation as scipy's ``Rotation.from_euler(order.upper(), angles, degrees=degrees)``: one
    elementary quaternion per axis, multiplied left to right.
    """
    half = np.asarray(angles, dtype=np.float64)
    half = (np.radians(half) if degrees else half) * 0.5
    out = None
    for k, axis in enumerate(order.upper()):
        q = np.zeros(half.shape[:-1] + (4,))
        q[..., _AXIS_INDEX[axis]] = np.sin(half[..., k])
        q[..., 3] = np.cos(half[..., k])
        out = q if out is None else quat_multiply(out, q)
    return out


def quat_to_euler(quats: np.ndarray, order: str) -> np.ndarray:
    """(..., 4) quaternions -> (..., 3) intrinsic Euler angles in degrees (``order``: three distinct axis letters).

    ``R = R_a(first) R_b(second) R_c(third)``, the middle angle in [-90, 90]; at gimbal lock (middle angle
    +-90 degrees) the third angle is 0 and the first carries the rest.
    """
    order = order.upper()
    if len(order) != 3 or len(set(order)) != 3 or set(order) - set(_AXIS_INDEX):
        raise ValueError(f"Euler order must be three distinct axes of XYZ, got {order!r}")
    i, j, k = (_AXIS_INDEX[a] for a in order)
    sign = 1.0 if (j - i) % 3 == 1 else -1.0  # +1 for the cyclic orders XYZ, YZX, ZXY
    m = quat_to_matrix(quats)
    middle = np.arcsin(np.clip(sign * m[..., i, k], -1.0, 1.0))
    first = np.arctan2(-sign * m[..., j, k], m[..., k, k])
    third = np.arctan2(-sign * m[..., i, j], m[..., i, i])
    lock = np.abs(m[..., i, k]) > 1.0 - 1e-12
    if np.any(lock):  # R = R_a(first) R_b(+-90): read the first angle from R R_b(middle)^T = R_a(first)
        half = np.zeros((*middle.shape, 4))
        half[..., j] = np.sin(-0.5 * middle)
        half[..., 3] = np.cos(-0.5 * middle)
        n = m @ quat_to_matrix(half)
        a1, a2 = (i + 1) % 3, (i + 2) % 3
        first = np.where(lock, np.arctan2(n[..., a2, a1], n[..., a1, a1]), first)
        third = np.where(lock, 0.0, third)
    return np.degrees(np.stack([first, middle, third], axis=-1))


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


def positive_w(quats: np.ndarray) -> np.ndarray:
    """The same rotations (..., 4), each written with w >= 0 (q and -q are one rotation): the hemisphere sums,
    means and logarithms of rotations need."""
    return np.where(quats[..., 3:] < 0, -quats, quats)


def quat_log(quats: np.ndarray) -> np.ndarray:
    """Rotation vectors (..., 3) of unit quaternions (..., 4): axis times angle (radians), shortest arc."""
    q = positive_w(quats)
    s = np.linalg.norm(q[..., :3], axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, q[..., 3:])
    return q[..., :3] * np.where(s < _EPS, 2.0, angle / np.maximum(s, _EPS))


def quat_mean(quats: np.ndarray, axis: int = 0) -> np.ndarray:
    """The mean rotation of unit quaternions along ``axis``: each turned into the hemisphere of w >= 0, summed
    and normalised (the chordal mean; within a few degrees of each other, as a joint's changes over a clip are,
    it is the geodesic one to far under a degree)."""
    q = positive_w(quats).sum(axis=axis)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def rotate_about(vectors: np.ndarray, angle: np.ndarray, axis: str) -> np.ndarray:
    """Rotate (..., 3) vectors about the coordinate axis ``axis`` ("X", "Y" or "Z") by ``angle`` radians.

    Written out as cos/sin: a planar rotation needs no quaternion, and it broadcasts a single vector
    against many angles. About Y, +Z turns towards +X.
    """
    k = _AXIS_INDEX[axis.upper()]
    i, j = (k + 1) % 3, (k + 2) % 3
    c, s = np.cos(angle), np.sin(angle)
    v = np.asarray(vectors, dtype=np.float64)
    out = np.empty((*np.broadcast_shapes(v.shape[:-1], np.shape(c)), 3))
    vi, vj = v[..., i], v[..., j]
    out[..., i] = c * vi - s * vj
    out[..., j] = s * vi + c * vj
    out[..., k] = v[..., k]
    return out


def two_vector_frame(primary: np.ndarray, secondary: np.ndarray, axes: str = "XY") -> tuple[np.ndarray, np.ndarray]:
    """Right-handed frames (..., 3, 3) whose ``axes[0]`` column is ``primary`` and ``axes[1]`` column lies
    toward ``secondary`` (orthogonalised onto it); the third column completes the frame.

    Also returns a mask of the frames where both vectors were usable (the others are identity).
    """
    first, second = (_AXIS_INDEX[a] for a in axes.upper())
    third = 3 - first - second
    a, ok_a = normalise(primary)
    b, ok_b = normalise(secondary - np.add.reduce(secondary * a, axis=-1)[..., None] * a)
    frame = np.empty((*a.shape, 3))
    frame[..., first], frame[..., second] = a, b
    frame[..., third] = cross(a, b) if (second - first) % 3 == 1 else cross(b, a)
    ok = ok_a & ok_b
    if not ok.all():
        frame[~ok] = np.eye(3)
    return frame, ok


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis (np.cross is several times slower on small arrays, same result)."""
    return a[..., _CROSS_1] * b[..., _CROSS_2] - a[..., _CROSS_2] * b[..., _CROSS_1]


_CROSS_1, _CROSS_2 = np.array([1, 2, 0]), np.array([2, 0, 1])


def normalise(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors and a mask of the ones that were long enough to normalise (the others become 0)."""
    norm = np.sqrt(np.add.reduce(v * v, axis=-1))
    ok = norm > _EPS
    if ok.all():
        return v / norm[..., None], ok
    return np.where(ok[..., None], v / np.where(ok, norm, 1.0)[..., None], 0.0), ok
