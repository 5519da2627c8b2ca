"""Res-LGAN networks and their model files.

A model file is ``torch.save`` of plain data only (state_dicts, lists, numbers, strings), so
``torch.load(path, weights_only=True)`` reads it: ``{"format", "generator"?, "refine", "meta"}``.
``meta`` carries everything needed to rebuild and use the networks: layer sizes, the styles in
embedding order, the neutral style, normalisation mean/std, fps, variant, the refine window.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from reslgan.models.discriminator import Discriminator, DiscriminatorConfig
from reslgan.models.generator import Generator, GeneratorConfig, ResidualLSTMStack
from reslgan.models.refine import RefineConfig, RefineNet, refine_windowed

GAN_FORMAT = "reslgan-gan-v1"
REFINE_FORMAT = "reslgan-refine-v1"

__all__ = [
    "Discriminator", "DiscriminatorConfig", "Generator", "GeneratorConfig", "RefineConfig", "RefineNet",
    "ResidualLSTMStack", "TrainedModel", "TrainedRefine", "load_refine", "load_trained", "refine_windowed",
    "save_refine", "save_trained", "GAN_FORMAT", "REFINE_FORMAT",
]  # fmt: skip


def _load(path: Path, fmt: str) -> dict:
    path = Path(path)
    try:
        obj = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: model file not found") from None
    except Exception as exc:  # a truncated or foreign file
        raise ValueError(f"{path}: not a readable reslgan model file ({exc})") from exc
    if not isinstance(obj, dict) or obj.get("format") != fmt:
        got = obj.get("format") if isinstance(obj, dict) else type(obj).__name__
        raise ValueError(f"{path}: expected a {fmt!r} model file, found {got!r}")
    return obj


def _to_numpy(x: object) -> np.ndarray:
    return np.asarray(x.numpy() if isinstance(x, torch.Tensor) else x, dtype=np.float32)


@dataclass
class TrainedRefine:
    """A pretrained refine net with the normalisation it was trained under."""

    refine: RefineNet
    mean: np.ndarray
    std: np.ndarray
    fps: float
    window: int
    config: dict = field(default_factory=dict)
    styles: list[str] = field(default_factory=list)

    def normalise(self, features: np.ndarray) -> torch.Tensor:
        return torch.as_tensor((np.asarray(features, np.float32) - self.mean) / self.std)

    @torch.no_grad()
    def encode(self, features: np.ndarray) -> list[np.ndarray]:
        """Hidden activations ``[(C_k, T_k), ...]`` of unnormalised features (T, 66)."""
        return [a[0].numpy() for a in self.refine.encode(self.normalise(features)[None])]

    @torch.no_grad()
    def reconstruct(self, features: np.ndarray) -> np.ndarray:
        """R over unnormalised features (T, 66) in overlapping windows, back in feature units."""
        y = refine_windowed(self.refine, self.normalise(features), self.window)
        return y.numpy().astype(np.float64) * self.std + self.mean


def save_refine(path: Path, refine: RefineNet, meta: dict) -> None:
    from reslgan.train.checkpoint import save_torch  # models do not depend on training at import

    save_torch({"format": REFINE_FORMAT, "refine": refine.state_dict(), "meta": meta}, path)


def load_refine(path: Path) -> TrainedRefine:
    """Rebuild a refine net from its model file (``weights_only`` load), in eval mode on the CPU."""
    obj = _load(path, REFINE_FORMAT)
    meta = obj["meta"]
    refine = RefineNet(RefineConfig(**meta["refine_config"]))
    refine.load_state_dict(obj["refine"])
    refine.eval()
    return TrainedRefine(refine, _to_numpy(meta["mean"]), _to_numpy(meta["std"]), float(meta["fps"]),
                         int(meta["window"]), meta.get("config", {}), list(meta.get("styles", [])))  # fmt: skip


@dataclass
class TrainedModel:
    """A trained generator and refine net, ready to stylise unnormalised feature clips."""

    generator: Generator
    refine: RefineNet
    styles: list[str]
    mean: np.ndarray
    std: np.ndarray
    variant: str
    config: dict
    fps: float
    neutral: str = "neutral"
    refine_window: int = 120
    refine_hop: int = 60

    def style_id(self, style: str) -> int:
        if style not in self.styles:
            raise ValueError(
                f"unknown style {style!r}: this model maps {self.neutral!r} motion to {', '.join(self.styles)}"
            )
        return self.styles.index(style)

    @torch.no_grad()
    def stylize(self, features: np.ndarray, style: str) -> np.ndarray:
        """Stylised features (T, 66) float64 of unnormalised neutral features (T, 66).

        G runs once over the whole clip (its LSTMs take any length); R runs on overlapping windows of
        its training length, blended, unless the variant is ``no_refine`` (then the output is M).
        """
        sid = self.style_id(style)
        f = np.asarray(features)
        if f.ndim != 2 or f.shape[1] != self.mean.shape[0] or f.shape[0] < 2:
            raise ValueError(f"features must be (T>=2, {self.mean.shape[0]}), got {f.shape}")
        dev = next(self.generator.parameters()).device
        x = torch.as_tensor((f.astype(np.float32) - self.mean) / self.std, device=dev)
        m = self.generator(x[None], torch.tensor([sid], device=dev))[0]
        if self.variant != "no_refine":
            m = refine_windowed(self.refine, m, self.refine_window, self.refine_hop)
        return m.cpu().numpy().astype(np.float64) * self.std + self.mean

    def to(self, device: str | torch.device) -> TrainedModel:
        self.generator.to(device)
        self.refine.to(device)
        return self


def save_trained(path: Path, generator: Generator, refine: RefineNet, meta: dict) -> None:
    from reslgan.train.checkpoint import save_torch

    state = {"format": GAN_FORMAT, "generator": generator.state_dict(), "refine": refine.state_dict(), "meta": meta}
    save_torch(state, path)


def load_trained(path: Path) -> TrainedModel:
    """Rebuild generator and refine net from a GAN model file (``weights_only`` load), eval mode, CPU."""
    obj = _load(path, GAN_FORMAT)
    meta = obj["meta"]
    styles = list(meta["styles"])
    gen = Generator(len(styles), GeneratorConfig(**meta["generator_config"]))
    gen.load_state_dict(obj["generator"])
    refine = RefineNet(RefineConfig(**meta["refine_config"]))
    refine.load_state_dict(obj["refine"])
    gen.eval()
    refine.eval()
    return TrainedModel(
        gen, refine, styles, _to_numpy(meta["mean"]), _to_numpy(meta["std"]), str(meta["variant"]),
        meta.get("config", {}), float(meta["fps"]), str(meta["neutral"]), int(meta["refine_window"]),
        int(meta["refine_hop"]),
    )  # fmt: skip
