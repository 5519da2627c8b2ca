"""Res-LGAN discriminator: a feature module over the motion and a difference module over its
frame-to-frame changes, merged into one style-conditioned realism score.

Both modules are strided 1-D convolutions pooled over time, so any clip length T >= 2 works and
the score sees both pose (feature module) and dynamics (difference module: ``x[t+1] - x[t]``).
Convolutions rather than LSTMs keep the WGAN-GP gradient penalty (a double backward) available on
every backend, cuDNN included, and make a discriminator step cheap on a CPU.
The style enters as a projection (Miyato & Koyama 2018): ``score = w . phi + embed(style) . phi``.

``inputs="pose"`` shows D only the 63 local-pose values (and their changes), not the root velocities: real
tired and old walks are slower than neutral ones, so a D that sees the speed rewards G for changing it.
The default ``"all"`` is the paper's form.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn

from reslgan.data.features import N_POSE

DISCRIMINATOR_INPUTS = ("all", "pose")


@dataclass(frozen=True)
class DiscriminatorConfig:
    """``channels`` per conv layer, ``layers`` strided conv layers in each module."""

    n_features: int = 66
    channels: int = 64
    kernel: int = 5
    layers: int = 2
    inputs: str = "all"

    def __post_init__(self) -> None:
        if self.inputs not in DISCRIMINATOR_INPUTS:
            raise ValueError(
                f"discriminator inputs must be one of {', '.join(DISCRIMINATOR_INPUTS)}, got {self.inputs!r}"
            )

    @property
    def n_seen(self) -> int:
        """How many feature channels D looks at."""
        return N_POSE if self.inputs == "pose" else self.n_features

    def to_dict(self) -> dict:
        return asdict(self)


class _TemporalEncoder(nn.Module):
    """Strided conv stack, then mean over time: (B, T, F) -> (B, C)."""

    def __init__(self, n_in: int, channels: int, kernel: int, layers: int) -> None:
        super().__init__()
        mods: list[nn.Module] = []
        for i in range(layers):
            mods += [
                nn.Conv1d(n_in if i == 0 else channels, channels, kernel, stride=2, padding=kernel // 2),
                nn.LeakyReLU(0.2),
            ]
        self.net = nn.Sequential(*mods)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x.transpose(1, 2)).mean(dim=2)


class Discriminator(nn.Module):
    """D(x, style): (B, T, 66) normalised features and (B,) style ids -> (B,) realism scores."""

    def __init__(self, n_styles: int, config: DiscriminatorConfig | None = None) -> None:
        super().__init__()
        cfg = config or DiscriminatorConfig()
        self.config = cfg
        c = cfg.channels
        self.feature = _TemporalEncoder(cfg.n_seen, c, cfg.kernel, cfg.layers)
        self.difference = _TemporalEncoder(cfg.n_seen, c, cfg.kernel, cfg.layers)
        self.merge = nn.Sequential(nn.Linear(2 * c, c), nn.LeakyReLU(0.2))
        self.score = nn.Linear(c, 1)
        self.style_embedding = nn.Embedding(n_styles, c)

    def forward(self, x: torch.Tensor, style: torch.Tensor) -> torch.Tensor:
        if x.dim() != 3 or x.shape[1] < 2 or x.shape[2] != self.config.n_features:
            raise ValueError(
                f"discriminator input must be (B, T>=2, {self.config.n_features}), got {tuple(x.shape)}"
            )
        phi = self.features(x)
        return self.score(phi).squeeze(1) + (self.style_embedding(style) * phi).sum(dim=1)

    def features(self, x: torch.Tensor) -> torch.Tensor:
        """phi (B, C): what D sees of the pose (feature module) and its changes (difference module), merged."""
        x = x[..., : self.config.n_seen]
        diff = x[:, 1:] - x[:, :-1]
        return self.merge(torch.cat([self.feature(x), self.difference(diff)], dim=1))
