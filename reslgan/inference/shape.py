"""A style's change split into its posture and its dynamics, on the joints' own rotations.

The change of a stylized clip from its input, joint by joint, is the rotation ``r(t) = q_in(t)^-1 q_out(t)`` in
the joint's own frame (the hips' turns with the body, so a stoop reads the same on a turn). Its posture is the
clip's mean rotation ``m`` (what lasts the whole clip: a stoop, a head held low), its dynamics the rest
``d(t) = m^-1 r(t)`` (a sway, a wider swing). ``--posture-strength P``, ``--dynamics-strength D`` and ``--parts``
(a weight ``w`` per joint) give ``q(t) = q_in(t) m^(P w) d(t)^(D w)``; the hips' height change is split the same
way.

Why rotations and not the joints' positions: a constant offset of positions is no pose of rigid bones. Split on
positions, the IK that puts the bones back turned part of a held posture into sway: ``--dynamics-strength 0``
kept 0.18-0.28 of the dynamics on the val walks, ``--posture-strength 0`` 0.10-0.17 of the posture. On the
rotations a weight of 0 keeps a joint's input rotations exactly, so ``--parts upper`` leaves the legs as they
were.
"""

from __future__ import annotations

import numpy as np

from reslgan.mocap.rotations import IDENTITY, quat_inverse, quat_log, quat_mean, quat_multiply, slerp


def rotation_change(q_in: np.ndarray, q_out: np.ndarray) -> np.ndarray:
    """(T, J, 4) each joint's rotation from input to output in its own frame, ``q_in^-1 q_out``."""
    return quat_multiply(quat_inverse(q_in), q_out)


def change_parts(q_in: np.ndarray, q_out: np.ndarray, held: np.ndarray | None = None,
                 ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """The change's (posture (J, 4), dynamics (T, J, 4)) of local rotations (T, J, 4) (module docstring);
    ``held`` (J, 4): the posture to split against instead of the clip's mean (then one frame (J, 4) works too)."""
    r = rotation_change(q_in, q_out)
    m = quat_mean(r.reshape(-1, *r.shape[-2:]), axis=0) if held is None else np.asarray(held, np.float64)
    return m, quat_multiply(quat_inverse(m), r)


def change_vectors(q_in: np.ndarray, q_out: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``change_parts`` as rotation vectors (radians): posture (J, 3), dynamics (T, J, 3)."""
    m, d = change_parts(q_in, q_out)
    return quat_log(m), quat_log(d)


def shaped_motion(
    q_in: np.ndarray, root_in: np.ndarray, q_out: np.ndarray, root_out: np.ndarray, posture: float, dynamics: float,
    weights: np.ndarray, held: np.ndarray | None = None, held_root: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Local rotations (T, J, 4) and root (T, 3) of the input plus ``posture`` x its change's posture and
    ``dynamics`` x its dynamics, joint j's times ``weights[j]`` (J,); the root's change (the hips' height, the
    path is the input's) by the root joint's weight the same way. ``held`` (J, 4) / ``held_root`` (3,): the
    posture to split against (a stream's running estimate; default the clip's own mean); one frame ((J, 4),
    (3,)) works too."""
    m, d = change_parts(q_in, q_out, held)
    w = np.asarray(weights, np.float64)
    lift = slerp(np.broadcast_to(IDENTITY, m.shape), m, posture * w)
    moving = slerp(np.broadcast_to(IDENTITY, d.shape), d, np.broadcast_to(dynamics * w, d.shape[:-1]))
    q = quat_multiply(q_in, quat_multiply(lift, moving))
    change = np.asarray(root_out, np.float64) - root_in
    mean = change.reshape(-1, 3).mean(axis=0) if held_root is None else np.asarray(held_root, np.float64)
    root = root_in + w[0] * (posture * mean + dynamics * (change - mean))
    return q, root
