"""Refine net R: a small 1-D convolutional auto-encoder of motion (conv + max-pool, then upsample + conv).

Pretrained to reconstruct real motions of every style, then frozen: during GAN training the
refinement loss ``|R(M) - M|^2`` pulls the generator's output toward what R can reproduce, i.e.
toward the manifold of natural motion, and at inference ``R(M)`` cleans up the generated motion.
Any length T works: the clip is padded (edge-replicated) to a multiple of the total pooling factor and
cropped back. ``upsample="linear"`` (the default preset) interpolates between the pooled frames; the
paper-era ``"nearest"`` repeats them, which leaves a step every ``pool ** levels`` frames: jitter in R's
output. ``encode`` exposes the hidden activations (for Gram-matrix style baselines and distances).
"""

from __future__ import annotations

import itertools
from dataclasses import asdict, dataclass

import torch
import torch.nn.functional as F
from torch import nn

from reslgan.data.filters import blend_weights
from reslgan.data.windows import window_starts
from reslgan.inference.output import REFINE_MODES, combine, lowpass_taps, refined_inputs

__all__ = ["REFINE_MODES", "RefineConfig", "RefineNet", "blend_weights", "refine_output", "refine_windowed"]


@dataclass(frozen=True)
class RefineConfig:
    """``channels`` per encoder level (each level: conv, ReLU, max-pool by ``pool``)."""

    n_features: int = 66
    channels: tuple[int, ...] = (128, 128)
    kernel: int = 5
    pool: int = 2
    dropout: float = 0.1
    upsample: str = "nearest"

    def __post_init__(self) -> None:
        object.__setattr__(self, "channels", tuple(int(c) for c in self.channels))
        if not self.channels:
            raise ValueError("refine net needs at least one encoder level")
        if self.upsample not in ("nearest", "linear"):
            raise ValueError(f"refine upsample must be 'nearest' or 'linear', got {self.upsample!r}")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["channels"] = list(self.channels)
        return d


class RefineNet(nn.Module):
    """Auto-encoder on (B, T, 66) normalised features; input dropout makes it denoising."""

    def __init__(self, config: RefineConfig | None = None) -> None:
        super().__init__()
        cfg = config or RefineConfig()
        self.config = cfg
        pad = cfg.kernel // 2
        widths = (cfg.n_features, *cfg.channels)
        self.dropout = nn.Dropout(cfg.dropout)
        rev = widths[::-1]
        self.enc = nn.ModuleList(nn.Conv1d(a, b, cfg.kernel, padding=pad) for a, b in itertools.pairwise(widths))
        self.dec = nn.ModuleList(nn.Conv1d(a, b, cfg.kernel, padding=pad) for a, b in itertools.pairwise(rev))

    @property
    def factor(self) -> int:
        """Total temporal down-sampling: T is padded to a multiple of this."""
        return self.config.pool ** len(self.config.channels)

    def _pad(self, x: torch.Tensor) -> tuple[torch.Tensor, int]:
        if x.dim() != 3 or x.shape[-1] != self.config.n_features:
            raise ValueError(f"refine net input must be (B, T, {self.config.n_features}), got {tuple(x.shape)}")
        t = x.shape[1]
        extra = (-t) % self.factor
        h = x.transpose(1, 2)
        if extra:
            h = F.pad(h, (0, extra), mode="replicate")
        return h, t

    def _encode(self, h: torch.Tensor) -> list[torch.Tensor]:
        acts = []
        for conv in self.enc:
            h = F.max_pool1d(F.relu(conv(h)), self.config.pool)
            acts.append(h)
        return acts

    def encode(self, x: torch.Tensor) -> list[torch.Tensor]:
        """Hidden activations of each encoder level, channels first: ``[(B, C_k, ceil(T / pool^k)), ...]``."""
        h, _ = self._pad(x)
        return self._encode(h)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h, t = self._pad(x)
        h = self._encode(self.dropout(h))[-1]
        for i, conv in enumerate(self.dec):
            h = conv(F.interpolate(h, scale_factor=self.config.pool, mode=self.config.upsample))
            if i < len(self.dec) - 1:
                h = F.relu(h)
        return h[:, :, :t].transpose(1, 2)


@torch.no_grad()
def refine_windowed(model: RefineNet, x: torch.Tensor, window: int, hop: int | None = None) -> torch.Tensor:
    """R over a long clip (T, 66) as overlapping windows, blended with tapered weights.

    R was trained on ``window``-frame windows; running it on windows of that length keeps it inside
    its training regime however long the clip is. Windows go through R as one batch.
    """
    hop = hop or max(1, window // 2)
    t = x.shape[0]
    starts = window_starts(t, window, hop, whole_if_short=True).tolist()
    if len(starts) == 1:
        return model(x[None])[0]
    batch = torch.stack([x[s : s + window] for s in starts])
    out = model(batch)
    w = torch.as_tensor(blend_weights(window), dtype=x.dtype, device=x.device)[:, None]
    acc = torch.zeros_like(x)
    norm = torch.zeros((t, 1), dtype=x.dtype, device=x.device)
    for s, y in zip(starts, out, strict=True):
        acc[s : s + window] += w * y
        norm[s : s + window] += w
    return acc / norm


def gaussian_kernel(sigma: float) -> torch.Tensor:
    """The output stage's low-pass taps (``inference.output.lowpass_taps``) as a float32 tensor."""
    return torch.as_tensor(lowpass_taps(sigma), dtype=torch.float32)


def smooth_time(x: torch.Tensor, sigma: float) -> torch.Tensor:
    """(B, T, C) or (T, C) Gaussian-filtered along T (edges replicated, so a constant stays constant)."""
    if sigma <= 0:
        return x
    batched = x.dim() == 3
    h = (x if batched else x[None]).transpose(1, 2)
    kernel = gaussian_kernel(sigma).to(x)
    r, c = kernel.shape[0] // 2, h.shape[1]
    out = F.conv1d(F.pad(h, (r, r), mode="replicate"), kernel[None, None].expand(c, 1, -1), groups=c).transpose(1, 2)
    return out if batched else out[0]


def refine_output(
    mode: str, refine, motion: torch.Tensor, neutral: torch.Tensor, smooth_sigma: float = 0.0, strength: float = 1.0
) -> torch.Tensor:
    """The stylised motion of G's ``motion`` for input ``neutral`` under refine ``mode`` (``refine``: a callable R),
    on torch tensors: ``inference.output.combine`` (the one output stage) with torch's R and low-pass."""
    need = refined_inputs(mode)
    r_m = refine(motion) if "motion" in need else None
    r_i = refine(neutral) if "neutral" in need else None
    lowpass = (lambda c: smooth_time(c, smooth_sigma)) if smooth_sigma > 0 else None
    return combine(mode, motion, neutral, r_m, r_i, lowpass, strength)
