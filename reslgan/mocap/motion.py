"""A motion clip: a skeleton plus per-frame local rotations and translations, as a BVH holds them.

Rotations are kept as the Euler angles (degrees) the file wrote, in each joint's own rotation order,
so an unmodified clip writes back to the same numbers. ``rotations()`` turns them into quaternions
(scalar-last, ``reslgan.mocap.rotations``) for kinematics.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from reslgan.mocap.rotations import euler_to_quat, quat_to_euler
from reslgan.mocap.skeleton import Skeleton

POSITION_CHANNELS = ("Xposition", "Yposition", "Zposition")


@dataclass
class Motion:
    """One clip.

    skeleton: the hierarchy (offsets in the file's units).
    channels: per joint, the channel names in file order (e.g. ``("Xposition", ..., "Zrotation", ...)``);
        a joint may have 0, 3 or 6 channels.
    rotation_orders: per joint, the intrinsic Euler order as three upper-case letters, e.g. ``"ZYX"``,
        taken from the order of its rotation channels (``"ZYX"`` for joints without rotation channels).
    euler: (T, J, 3) float64 degrees; ``euler[t, j, k]`` is the angle about axis ``rotation_orders[j][k]``.
    translations: (T, J, 3) float64 local translations: the position channels where a joint has them,
        else its rest offset.
    fps: frames per second.
    source: where the clip came from (a path), for error messages and indexes.
    """

    skeleton: Skeleton
    channels: tuple[tuple[str, ...], ...]
    rotation_orders: tuple[str, ...]
    euler: np.ndarray
    translations: np.ndarray
    fps: float
    source: str = ""
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        j = len(self.skeleton)
        self.euler = np.asarray(self.euler, dtype=np.float64)
        self.translations = np.asarray(self.translations, dtype=np.float64)
        if self.euler.ndim != 3 or self.euler.shape[1:] != (j, 3):
            raise ValueError(f"euler must be (T, {j}, 3), got {self.euler.shape}")
        if self.translations.shape != self.euler.shape:
            raise ValueError(f"translations must be {self.euler.shape}, got {self.translations.shape}")
        if len(self.channels) != j or len(self.rotation_orders) != j:
            raise ValueError("channels and rotation_orders need one entry per joint")
        if not self.fps > 0:
            raise ValueError(f"fps must be positive, got {self.fps}")

    @property
    def n_frames(self) -> int:
        return int(self.euler.shape[0])

    @property
    def n_joints(self) -> int:
        return len(self.skeleton)

    def rotations(self, joints: np.ndarray | None = None) -> np.ndarray:
        """Local rotations as quaternions (T, J, 4), scalar-last, of every joint or of ``joints`` only.

        ``joints`` (indices) lets a caller convert only the joints it needs (iClone rigs have 100).
        """
        joints = np.arange(self.n_joints) if joints is None else np.asarray(joints, dtype=np.int64)
        orders = [self.rotation_orders[j] for j in joints]
        quats = np.empty((self.n_frames, len(joints), 4))
        for order in set(orders):
            cols = [k for k, o in enumerate(orders) if o == order]
            quats[:, cols] = euler_to_quat(self.euler[:, joints[cols]], order)
        return quats

    def slice(self, start: int, stop: int | None = None) -> Motion:
        """Frames [start, stop) as a new clip."""
        return replace(self, euler=self.euler[start:stop].copy(), translations=self.translations[start:stop].copy())


def from_quaternions(
    skeleton: Skeleton,
    quats: np.ndarray,
    root_positions: np.ndarray,
    fps: float,
    order: str = "ZYX",
    source: str = "",
) -> Motion:
    """Build a clip with 6 channels on the root and 3 rotation channels elsewhere, from local quaternions.

    quats: (T, J, 4) scalar-last local rotations; root_positions: (T, 3) in the skeleton's units.
    """
    quats = np.asarray(quats, dtype=np.float64)
    t, j = quats.shape[:2]
    euler = quat_to_euler(quats, order)
    translations = np.broadcast_to(skeleton.offsets, (t, j, 3)).copy()
    translations[:, 0] = root_positions
    rot_channels = tuple(f"{axis}rotation" for axis in order)
    channels = (POSITION_CHANNELS + rot_channels,) + (rot_channels,) * (j - 1)
    return Motion(skeleton, channels, (order,) * j, euler, translations, fps, source)
