"""Res-LGAN generator: linear+LSTM encoder, residual LSTM transfer stack, linear+LSTM decoder.

The generator maps normalised neutral features (B, T, 66) and a target style id to stylised
features of the same shape. Its output is ``input + change``: content passes straight through
and the network only has to learn the change the style makes, as the paper puts it. The style
enters as an embedding added to the transfer module's input, so one generator serves every style.
All recurrent layers run over the whole clip, so any length T works (training windows or full clips).

``keep_root`` (off in the paper's form) keeps content by construction rather than by a loss weight: the
decoder predicts only the 63 local-pose values; the three root channels (turning, forward, sideways
velocity) are the input's, and so is the hips' horizontal offset from the root, so the path and the speed are
the input's exactly.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn

from reslgan.data.features import HIPS_HORIZONTAL, N_POSE


@dataclass(frozen=True)
class GeneratorConfig:
    """Layer sizes and the content switches. ``enc_hidden`` is the first (wide) linear layer; ``hidden`` the LSTM
    width. The defaults of the switches are the paper's form, so model files written before them load unchanged."""

    n_features: int = 66
    enc_hidden: int = 128
    hidden: int = 96
    transfer_layers: int = 2
    output_init_scale: float = 0.1
    keep_root: bool = False
    posture_prior: str = "none"  # how training sets ``Generator.posture_prior`` (inference.posture.POSTURE_PRIORS)

    def to_dict(self) -> dict:
        return asdict(self)


class ResidualLSTMStack(nn.Module):
    """``h <- h + LSTM_k(h)`` for each layer k: the skip has no parameters of its own.

    When every LSTM outputs zero the stack is exactly the identity, so an untrained or lightly
    trained transfer module leaves the encoded content untouched.
    """

    def __init__(self, width: int, n_layers: int) -> None:
        super().__init__()
        self.layers = nn.ModuleList(nn.LSTM(width, width, batch_first=True) for _ in range(n_layers))

    def forward(self, h: torch.Tensor) -> torch.Tensor:
        for lstm in self.layers:
            h = h + lstm(h)[0]
        return h


class Generator(nn.Module):
    """G(I, style): stylised motion M with the same shape as the normalised neutral input I."""

    def __init__(self, n_styles: int, config: GeneratorConfig | None = None) -> None:
        super().__init__()
        if n_styles < 1:
            raise ValueError(f"the generator needs at least one target style, got {n_styles}")
        cfg = config or GeneratorConfig()
        self.config = cfg
        self.n_styles = n_styles
        f, e, h = cfg.n_features, cfg.enc_hidden, cfg.hidden
        self.n_out = N_POSE if cfg.keep_root else f
        # Down-sampling encoder: two linear layers (66 -> e -> h) then two LSTM layers.
        self.enc_linear = nn.Sequential(nn.Linear(f, e), nn.LeakyReLU(0.2), nn.Linear(e, h), nn.LeakyReLU(0.2))
        self.enc_lstm = nn.LSTM(h, h, num_layers=2, batch_first=True)
        self.style_embedding = nn.Embedding(n_styles, h)
        self.transfer = ResidualLSTMStack(h, cfg.transfer_layers)
        # Up-sampling decoder: an LSTM then two linear layers (h -> e -> 66, or 63 with keep_root).
        self.dec_lstm = nn.LSTM(h, h, batch_first=True)
        self.dec_linear = nn.Sequential(nn.Linear(h, e), nn.LeakyReLU(0.2), nn.Linear(e, self.n_out))
        with torch.no_grad():
            # A small last layer starts G close to the identity (M ~ I): training learns the change.
            self.dec_linear[-1].weight.mul_(cfg.output_init_scale)
            self.dec_linear[-1].bias.zero_()
        # The posture prior (normalised units, one row per style): a constant change G starts from and refines.
        # Zero leaves G as the paper has it; training sets it to each style's mean pose offset from neutral at the
        # same speed (reslgan.inference.posture), so a style that is a large sustained change of posture (old, tired)
        # need not be grown out of a near-identity start against the terms that keep the change small and slow.
        self.register_buffer("posture_prior", torch.zeros(n_styles, self.n_out))
        # With keep_root the hips' horizontal offset from the root (zero by the features' definition) is the
        # input's too, so the path is the input's exactly, not only its root channels. Not saved: it follows
        # from keep_root.
        mask = torch.ones(self.n_out)
        if cfg.keep_root:
            mask[list(HIPS_HORIZONTAL)] = 0.0
        self.register_buffer("change_mask", mask, persistent=False)

    def forward(self, x: torch.Tensor, style: torch.Tensor) -> torch.Tensor:
        """``x`` (B, T, 66) normalised features, ``style`` (B,) long style ids -> (B, T, 66)."""
        if x.dim() != 3 or x.shape[-1] != self.config.n_features:
            raise ValueError(f"generator input must be (B, T, {self.config.n_features}), got {tuple(x.shape)}")
        h = self.enc_lstm(self.enc_linear(x))[0]
        h = self.transfer(h + self.style_embedding(style)[:, None, :])
        delta = self.dec_linear(self.dec_lstm(h)[0])
        return self._add(x, delta + self.posture_prior[style][:, None, :])

    def _add(self, x: torch.Tensor, delta: torch.Tensor) -> torch.Tensor:
        if self.n_out == x.shape[-1]:
            return x + delta
        return torch.cat([x[..., : self.n_out] + delta * self.change_mask, x[..., self.n_out :]], dim=-1)
