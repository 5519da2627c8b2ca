"""Differentiable torch twins of ``reslgan.data.features`` for training losses, on batches (B, T, 66).

Same layout and integration as ``features.decode`` (cumulative sums of the turning velocity and of
the root velocities rotated by the running heading), starting at the origin with heading 0 unless
a ``start`` (B, 3) ``[x, z, heading]`` is given. The last frame's velocities are not used.
"""

from __future__ import annotations

import torch

from reslgan.data.features import FORWARD, N_FEATURES, N_JOINTS, POSITIONS, SIDEWAYS, TURN
from reslgan.mocap.skeleton import CANONICAL

_PARENTS = [int(p) for p in CANONICAL.parents[1:]]


def _check(features: torch.Tensor) -> torch.Tensor:
    if features.dim() != 3 or features.shape[-1] != N_FEATURES:
        raise ValueError(f"features must be (B, T, {N_FEATURES}), got {tuple(features.shape)}")
    return features


def _rotate_y(x: torch.Tensor, z: torch.Tensor, angle: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(x, z) rotated about +Y by ``angle`` (broadcast); the same formula as ``features.rotate_y``."""
    c, s = torch.cos(angle), torch.sin(angle)
    return c * x + s * z, c * z - s * x


def _integrate(features: torch.Tensor, fps: float, start: torch.Tensor | None) -> torch.Tensor:
    """Root ``[x, z, heading]`` (B, T, 3) by cumulative sums (heading unwrapped)."""
    f = _check(features)
    b = f.shape[0]
    zero = f.new_zeros(b, 1)
    heading = torch.cat([zero, torch.cumsum(f[:, :-1, TURN], dim=1)], dim=1) / fps
    if start is not None:
        start = torch.as_tensor(start, dtype=f.dtype, device=f.device).expand(b, 3)
        heading = heading + start[:, 2:3]
    dx, dz = _rotate_y(f[:, :-1, SIDEWAYS], f[:, :-1, FORWARD], heading[:, :-1])
    x = torch.cat([zero, torch.cumsum(dx, dim=1)], dim=1) / fps
    z = torch.cat([zero, torch.cumsum(dz, dim=1)], dim=1) / fps
    if start is not None:
        x = x + start[:, 0:1]
        z = z + start[:, 1:2]
    return torch.stack([x, z, heading], dim=-1)


def local_positions_torch(features: torch.Tensor) -> torch.Tensor:
    """The root-relative, facing-aligned joint positions (B, T, 21, 3) of features (B, T, 66)."""
    f = _check(features)
    return f[..., POSITIONS].reshape(*f.shape[:2], N_JOINTS, 3)


def root_trajectory_torch(features: torch.Tensor, fps: float, with_heading: bool = False,
                          start: torch.Tensor | None = None) -> torch.Tensor:
    """Integrated root floor position (B, T, 2) ``[x, z]``; with ``with_heading`` (B, T, 3)
    ``[x, z, heading]`` (radians, unwrapped)."""
    traj = _integrate(features, float(fps), start)
    return traj if with_heading else traj[..., :2]


def decode_torch(features: torch.Tensor, fps: float, start: torch.Tensor | None = None) -> torch.Tensor:
    """World positions (B, T, 21, 3) from features (B, T, 66); matches ``features.decode``."""
    traj = _integrate(features, float(fps), start)
    local = local_positions_torch(features)
    heading = traj[..., 2:3]
    x, z = _rotate_y(local[..., 0], local[..., 2], heading)
    return torch.stack([x + traj[..., 0:1], local[..., 1], z + traj[..., 1:2]], dim=-1)


def bone_lengths_torch(features: torch.Tensor) -> torch.Tensor:
    """Canonical bone lengths (B, T, 20) from the local positions (rigid motion keeps lengths)."""
    local = local_positions_torch(features)
    return torch.linalg.vector_norm(local[..., 1:, :] - local[..., _PARENTS, :], dim=-1)


def joint_velocities_torch(features: torch.Tensor, fps: float) -> torch.Tensor:
    """Velocities (B, T-1, 21, 3) of the local (root-relative, facing-aligned) positions, m/s."""
    local = local_positions_torch(features)
    return (local[:, 1:] - local[:, :-1]) * float(fps)
