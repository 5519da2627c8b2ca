"""Res-LGAN losses: adversarial (WGAN-GP, BCE or hinge), refinement, and reconstruction.

The reconstruction loss keeps the stylised motion M anchored to the neutral input I where style
should not change it: root velocities (turning, forward, sideways), the integrated root
trajectory, bone lengths (against the canonical skeleton), joint velocities, the acceleration of the
change (``change_acceleration``) and, where the input's feet are planted, the feet (``foot_contact``:
their world velocity, ``foot_height``: their height).

Why the change's acceleration: the output's joint acceleration is at most the input's plus the change's
(|a_in + a_change| <= |a_in| + |a_change|), so a change that accelerates little cannot make the motion
shake, whatever the style does to posture and swing.
It works on de-normalised features so every term is in physical units (m, m/s, rad, rad/s).

Why the feet: with the root's path and speed kept, a style may change how the legs swing but not
where a planted foot stands; a foot that moves while the input's is planted is foot skating.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
import torch.nn.functional as F

from reslgan.data.features import N_FEATURES, ROOT
from reslgan.mocap.skeleton import CANONICAL, CONTACT_JOINTS
from reslgan.train import features_torch

ADVERSARIAL_KINDS = ("wgan-gp", "bce", "hinge")
RECONSTRUCTION_TERMS = (
    "root_velocity", "trajectory", "bone_length", "joint_velocity", "change_acceleration", "foot_contact",
    "foot_height",
)  # fmt: skip
#: The terms that need the input's foot contacts.
FOOT_TERMS = ("foot_contact", "foot_height")


def _check_kind(kind: str) -> None:
    if kind not in ADVERSARIAL_KINDS:
        raise ValueError(f"unknown adversarial loss {kind!r}; choose one of {', '.join(ADVERSARIAL_KINDS)}")


def d_adversarial(real: torch.Tensor, fake: torch.Tensor, kind: str) -> torch.Tensor:
    """Discriminator loss on real and fake scores (lower is better for D); no gradient penalty."""
    _check_kind(kind)
    if kind == "wgan-gp":
        return fake.mean() - real.mean()
    if kind == "bce":
        return F.softplus(-real).mean() + F.softplus(fake).mean()
    return F.relu(1.0 - real).mean() + F.relu(1.0 + fake).mean()


def g_adversarial(fake: torch.Tensor, kind: str) -> torch.Tensor:
    """Generator loss on fake scores (non-saturating for BCE)."""
    _check_kind(kind)
    if kind == "bce":
        return F.softplus(-fake).mean()
    return -fake.mean()


def gradient_penalty(
    critic: Callable[[torch.Tensor], torch.Tensor], real: torch.Tensor, fake: torch.Tensor, generator=None
) -> torch.Tensor:
    """WGAN-GP penalty ``E[(|grad D(x_hat)| - 1)^2]`` on random interpolates of real and fake.

    ``critic`` maps a batch to scores (style already bound). cuDNN is switched off for this pass
    because its RNN kernels have no double backward (the discriminator here is convolutional, but a
    user-swapped recurrent one would otherwise fail on CUDA).
    """
    alpha = torch.rand((real.shape[0], 1, 1), device=real.device, dtype=real.dtype, generator=generator)
    x_hat = (alpha * real + (1.0 - alpha) * fake).requires_grad_(True)
    with torch.backends.cudnn.flags(enabled=False):
        scores = critic(x_hat)
        (grad,) = torch.autograd.grad(scores.sum(), x_hat, create_graph=True)
    return ((grad.flatten(1).norm(dim=1) - 1.0) ** 2).mean()


def refinement_loss(refined: torch.Tensor, motion: torch.Tensor) -> torch.Tensor:
    """L2 between R(M) and M (normalised space): how far M is from what the refine net reproduces."""
    return F.mse_loss(refined, motion)


class ReconstructionLoss(torch.nn.Module):
    """Content-preservation terms between stylised M and neutral I, both normalised (B, T, 66)."""

    def __init__(self, mean: torch.Tensor, std: torch.Tensor, fps: float) -> None:
        super().__init__()
        self.register_buffer("mean", torch.as_tensor(mean, dtype=torch.float32).reshape(N_FEATURES))
        self.register_buffer("std", torch.as_tensor(std, dtype=torch.float32).reshape(N_FEATURES))
        bones = torch.as_tensor(CANONICAL.bone_lengths()[1:], dtype=torch.float32)
        self.register_buffer("canonical_bones", bones)
        self.fps = float(fps)

    def denormalise(self, x: torch.Tensor) -> torch.Tensor:
        return x * self.std + self.mean

    def forward(
        self, motion: torch.Tensor, neutral: torch.Tensor, contacts: torch.Tensor | None = None
    ) -> dict[str, torch.Tensor]:
        """Each term's mean squared error, keyed by ``RECONSTRUCTION_TERMS`` (the foot terms only with the
        input's ``contacts`` (B, T, 4) for LeftFoot, LeftToeBase, RightFoot, RightToeBase)."""
        m, i = self.denormalise(motion), self.denormalise(neutral)
        traj_m = features_torch.root_trajectory_torch(m, self.fps, with_heading=True)
        with torch.no_grad():
            traj_i = features_torch.root_trajectory_torch(i, self.fps, with_heading=True)
            vel_i = features_torch.joint_velocities_torch(i, self.fps)
        bones = features_torch.bone_lengths_torch(m)
        terms = {
            "root_velocity": F.mse_loss(m[..., ROOT], i[..., ROOT]),
            "trajectory": F.mse_loss(traj_m, traj_i),
            "bone_length": ((bones - self.canonical_bones) ** 2).mean(),
            "joint_velocity": F.mse_loss(features_torch.joint_velocities_torch(m, self.fps), vel_i),
            "change_acceleration": self.change_acceleration(m, i),
        }
        if contacts is not None:
            terms.update(self.feet(m, i, contacts))
        return terms

    def change_acceleration(self, m: torch.Tensor, i: torch.Tensor) -> torch.Tensor:
        """Mean squared acceleration ((m/s^2)^2) of the local-pose change M - I (zero for T < 3)."""
        change = features_torch.local_positions_torch(m) - features_torch.local_positions_torch(i)
        if change.shape[1] < 3:
            return change.new_zeros(())
        acc = (change[:, 2:] - 2.0 * change[:, 1:-1] + change[:, :-2]) * self.fps**2
        return (acc**2).sum(-1).mean()

    def feet(self, m: torch.Tensor, i: torch.Tensor, contacts: torch.Tensor) -> dict[str, torch.Tensor]:
        """Planted feet of the input stay planted: world velocity (m/s)^2 over steps where the joint is in
        contact in both frames, and height (m^2) over contact frames, output vs input."""
        feet = list(CONTACT_JOINTS)
        world_m = features_torch.decode_torch(m, self.fps)[:, :, feet]
        with torch.no_grad():
            world_i = features_torch.decode_torch(i, self.fps)[:, :, feet]
        c = contacts.to(m.dtype)
        step = c[:, 1:] * c[:, :-1]
        vel = (torch.diff(world_m, dim=1) - torch.diff(world_i, dim=1)) * self.fps
        height = world_m[..., 1] - world_i[..., 1]
        return {
            "foot_contact": ((vel**2).sum(-1) * step).sum() / step.sum().clamp_min(1.0),
            "foot_height": (height**2 * c).sum() / c.sum().clamp_min(1.0),
        }


def posture_loss(output_m: torch.Tensor, given_m: torch.Tensor, target_m: torch.Tensor) -> torch.Tensor:
    """Squared error (m^2, mean over windows and channels) of each window's mean pose change (B, C), output minus
    input, against its target style's posture offset ``target_m`` (B, C).

    Why: the prior starts G at the style's posture, but nothing kept it there; the adversarial signal alone let a
    slight posture win over the real one (old's posture change on the val walks was 0.23 of the real old walkers',
    in a direction only 0.24 aligned with it). The term pins the lasting part of the change, the clip mean, and
    leaves its time-varying part to D.
    """
    change = (output_m - given_m).mean(dim=1)
    return ((change - target_m) ** 2).mean()


def weighted_sum(terms: dict[str, torch.Tensor], weights: dict[str, float]) -> torch.Tensor:
    """Sum of ``weights[k] * terms[k]`` over the terms with a non-zero weight (zero weights skip NaN-free)."""
    total = None
    for key, value in terms.items():
        w = float(weights.get(key, 0.0))
        if w != 0.0:
            total = w * value if total is None else total + w * value
    if total is None:
        return next(iter(terms.values())).new_zeros(())
    return total
