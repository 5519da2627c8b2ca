"""Skeletons: joint names, parents and rest offsets, and the canonical 21-joint CMU skeleton.

The canonical skeleton is Holden's 21-joint subset of the CMU 31-joint skeleton. Its bone lengths
are fixed constants (metres), taken from the CMU MotionBuilder-2010 rest pose (left/right averaged,
intermediate zero-length joints collapsed), laid out as a clean T-pose: Y up, facing +Z, the
character's left on +X.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: One CMU BVH unit in metres ((1 / 0.45) * 2.54 / 100, as in the CMU ASF/AMC conversion).
CMU_UNIT_M = 0.056444

CANONICAL_NAMES: tuple[str, ...] = (
    "Hips",
    "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase",
    "RightUpLeg", "RightLeg", "RightFoot", "RightToeBase",
    "Spine", "Spine1", "Neck1", "Head",
    "LeftArm", "LeftForeArm", "LeftHand", "LeftHandIndex1",
    "RightArm", "RightForeArm", "RightHand", "RightHandIndex1",
)  # fmt: skip

CANONICAL_PARENTS = np.array(
    [-1, 0, 1, 2, 3, 0, 5, 6, 7, 0, 9, 10, 11, 10, 13, 14, 15, 10, 17, 18, 19], dtype=np.int64
)

#: Indices of the foot joints whose contacts are tracked: LeftFoot, LeftToeBase, RightFoot, RightToeBase.
CONTACT_JOINTS = (3, 4, 7, 8)


@dataclass(frozen=True)
class Skeleton:
    """A joint hierarchy: ``parents[j] < j`` for every non-root joint, ``parents[0] == -1``.

    ``offsets`` are rest-pose translations from parent to joint in the file's units. ``end_sites``
    maps a joint index to the offset of its BVH ``End Site`` (kept so a written BVH shows leaves).
    """

    names: tuple[str, ...]
    parents: np.ndarray
    offsets: np.ndarray
    end_sites: dict[int, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        parents = np.asarray(self.parents, dtype=np.int64)
        offsets = np.asarray(self.offsets, dtype=np.float64)
        object.__setattr__(self, "parents", parents)
        object.__setattr__(self, "offsets", offsets)
        n = len(self.names)
        if parents.shape != (n,) or offsets.shape != (n, 3):
            raise ValueError(f"skeleton of {n} joints needs parents ({n},) and offsets ({n}, 3)")
        if n == 0 or parents[0] != -1:
            raise ValueError("joint 0 must be the root (parents[0] == -1)")
        if n > 1 and np.any(parents[1:] >= np.arange(1, n)) or np.any(parents[1:] < 0):
            raise ValueError("every joint's parent must come before it")

    def __len__(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        """Index of a joint by name; raises KeyError naming the joint."""
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(f"no joint named {name!r}") from None

    def bone_lengths(self) -> np.ndarray:
        """Length of the bone from each joint's parent to the joint (0 for the root)."""
        lengths = np.linalg.norm(self.offsets, axis=1)
        lengths[0] = 0.0
        return lengths

    def children(self, joint: int) -> list[int]:
        return [int(j) for j in np.flatnonzero(self.parents == joint)]


def _canonical_offsets() -> np.ndarray:
    """Rest offsets of the canonical skeleton in metres (see module docstring)."""
    u = CMU_UNIT_M
    up_leg, leg, toe = 6.0370 * u, 7.8903 * u, 1.9909 * u  # CMU 31-joint bone lengths, L/R mean
    spine, spine1, neck, head = 1.8529 * u, 1.8967 * u, 1.8307 * u, 1.8396 * u
    fore_arm, hand, index1 = 4.7799 * u, 2.7603 * u, 0.7462 * u
    off = np.zeros((21, 3))
    off[1] = [1.9856 * u, -1.5928 * u, 1.1171 * u]  # hips -> LeftUpLeg (symmetrised CMU offset)
    off[5] = off[1] * [-1, 1, 1]
    for side in (0, 4):
        off[2 + side] = [0, -up_leg, 0]
        off[3 + side] = [0, -leg, 0]
        off[4 + side] = [0, -0.1267 * u, np.sqrt(toe**2 - (0.1267 * u) ** 2)]
    off[9] = [0, spine, 0]
    off[10] = [0, spine1, 0]
    off[11] = [0, neck, 0]
    off[12] = [0, head, 0]
    off[13] = [3.7425 * u, 0.6489 * u, -0.4425 * u]  # Spine1 -> LeftArm (symmetrised, via LeftShoulder)
    off[17] = off[13] * [-1, 1, 1]
    for side, sign in ((0, 1.0), (4, -1.0)):
        off[14 + side] = [sign * fore_arm, 0, 0]
        off[15 + side] = [sign * hand, 0, 0]
        off[16 + side] = [sign * index1, 0, 0]
    return off


def _canonical_end_sites() -> dict[int, np.ndarray]:
    u = CMU_UNIT_M
    return {
        4: np.array([0.0, 0.0, 1.0082 * u]),
        8: np.array([0.0, 0.0, 1.0082 * u]),
        12: np.array([0.0, 1.8563 * u, 0.0]),
        16: np.array([0.6016 * u, 0.0, 0.0]),
        20: np.array([-0.6016 * u, 0.0, 0.0]),
    }


CANONICAL = Skeleton(CANONICAL_NAMES, CANONICAL_PARENTS, _canonical_offsets(), _canonical_end_sites())


def canonical_leg_length() -> float:
    """Hip-joint to ankle length of the canonical skeleton (metres), used to scale root heights."""
    lengths = CANONICAL.bone_lengths()
    return float(lengths[2] + lengths[3])
