"""Res-LGAN networks, their model files and the device they run on.

A model file is ``torch.save`` of plain data only (state_dicts, lists, numbers, strings), so
``torch.load(path, weights_only=True)`` reads it: ``{"format", "generator"?, "refine", "meta"}``.
``meta`` carries everything needed to rebuild and use the networks: layer sizes, the styles in
embedding order, the neutral style, normalisation mean/std, fps, variant, the refine window and mode.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from reslgan.atomic import atomic_output
from reslgan.features import ROOT
from reslgan.models.discriminator import Discriminator, DiscriminatorConfig
from reslgan.models.generator import Generator, GeneratorConfig, ResidualLSTMStack
from reslgan.models.refine import REFINE_MODES, RefineConfig, RefineNet, refine_output, refine_windowed

GAN_FORMAT = "reslgan-gan-v1"
REFINE_FORMAT = "reslgan-refine-v1"
DEVICE_ENV = "RESLGAN_DEVICE"

__all__ = [
    "DEVICE_ENV", "STRENGTH_RANGE", "check_strength",
    "Discriminator", "DiscriminatorConfig", "Generator", "GeneratorConfig", "REFINE_MODES",
    "RefineConfig", "RefineNet", "ResidualLSTMStack", "TrainedModel", "TrainedRefine", "load_refine", "load_trained",
    "refine_output", "refine_windowed", "resolve_device", "save_refine", "save_torch", "save_trained", "torch_threads",
    "GAN_FORMAT", "REFINE_FORMAT",
]  # fmt: skip


def resolve_device(device: str = "auto") -> torch.device:
    """``auto``: the ``RESLGAN_DEVICE`` env var when set (Snakemake resources), else CUDA if present, else CPU."""
    if device == "auto":
        device = os.environ.get(DEVICE_ENV, "").strip() or ("cuda" if torch.cuda.is_available() else "cpu")
    dev = torch.device(device)
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise RuntimeError(f"device {device!r} requested (argument or {DEVICE_ENV}) but CUDA is not available")
    return dev


@contextmanager
def torch_threads(threads: int | None) -> Iterator[None]:
    """Run the block with ``threads`` torch intra-op threads (None: leave the setting), then restore it.

    Why: the thread count is the caller's (a Snakemake rule's ``threads``), not a global side effect of
    loading a model. Small nets gain little from more threads, and on a busy machine OpenMP workers that
    spin while waiting make them ~10x slower (bench/stylize.py, docs/training_config.md).
    """
    if threads is None:
        yield
        return
    before = torch.get_num_threads()
    torch.set_num_threads(int(threads))
    try:
        yield
    finally:
        torch.set_num_threads(before)


def save_torch(obj: object, path: str | Path) -> Path:
    """``torch.save`` to a temporary name beside ``path``, then rename (no half-written model file)."""
    with atomic_output(path) as tmp:
        torch.save(obj, tmp)
    return Path(path)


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


def save_refine(path: Path, refine: RefineNet, meta: dict) -> None:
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


#: Style strength: 0 is the input exactly, 1 the model's output, 2 twice its change.
STRENGTH_RANGE = (0.0, 2.0)


def check_strength(strength: float) -> float:
    """``strength`` as a float, or ValueError when it is outside ``STRENGTH_RANGE`` or not finite."""
    s = float(strength)
    if not (STRENGTH_RANGE[0] <= s <= STRENGTH_RANGE[1]):
        raise ValueError(f"style strength must be in [{STRENGTH_RANGE[0]:g}, {STRENGTH_RANGE[1]:g}], got {strength!r}")
    return s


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
    refine_mode: str = "full"
    smooth_sigma: float = 0.0
    paces: dict[str, float] = field(default_factory=dict)  # style -> walking pace relative to neutral (reslgan.pace)

    def style_id(self, style: str) -> int:
        if style not in self.styles:
            raise ValueError(
                f"unknown style {style!r}: this model maps {self.neutral!r} motion to {', '.join(self.styles)}"
            )
        return self.styles.index(style)

    @torch.no_grad()
    def stylize(self, features: np.ndarray, style: str, strength: float = 1.0) -> np.ndarray:
        """Stylised features (T, 66) float64 of unnormalised neutral features (T, 66).

        G runs once over the whole clip (its LSTMs take any length); R runs on overlapping windows of
        its training length, blended, as ``refine_mode`` says (``refine_output``). With ``keep_root`` the
        root channels are the input's own float64 values, bit for bit. ``strength`` scales the change
        (``check_strength``).
        """
        sid = self.style_id(style)
        strength = check_strength(strength)
        f = np.asarray(features, dtype=np.float64)
        if f.ndim != 2 or f.shape[1] != self.mean.shape[0] or f.shape[0] < 2:
            raise ValueError(f"features must be (T>=2, {self.mean.shape[0]}), got {f.shape}")
        dev = next(self.generator.parameters()).device
        x = torch.as_tensor((f.astype(np.float32) - self.mean) / self.std, device=dev)
        m = self.generator(x[None], torch.tensor([sid], device=dev))[0]

        def refine(z: torch.Tensor) -> torch.Tensor:
            return refine_windowed(self.refine, z, self.refine_window, self.refine_hop)

        out = refine_output(self.refine_mode, refine, m, x, self.smooth_sigma, strength).cpu().numpy()
        out = out.astype(np.float64) * self.std + self.mean
        if self.generator.config.keep_root:
            out[:, ROOT] = f[:, ROOT]
        return out

    def to(self, device: str | torch.device) -> TrainedModel:
        self.generator.to(device)
        self.refine.to(device)
        return self


def save_trained(path: Path, generator: Generator, refine: RefineNet, meta: dict) -> None:
    state = {"format": GAN_FORMAT, "generator": generator.state_dict(), "refine": refine.state_dict(), "meta": meta}
    save_torch(state, path)


def load_trained(path: Path) -> TrainedModel:
    """Rebuild generator and refine net from a GAN model file (``weights_only`` load), eval mode, CPU."""
    obj = _load(path, GAN_FORMAT)
    meta = obj["meta"]
    styles = list(meta["styles"])
    gen = Generator(len(styles), GeneratorConfig(**meta["generator_config"]))
    state = dict(obj["generator"])
    state.setdefault("posture_prior", gen.posture_prior)  # files written before the prior: a zero prior
    gen.load_state_dict(state)
    refine = RefineNet(RefineConfig(**meta["refine_config"]))
    refine.load_state_dict(obj["refine"])
    gen.eval()
    refine.eval()
    # Files written before refine modes existed: no_refine output M, every other variant R(M).
    mode = meta.get("refine_mode") or ("none" if meta["variant"] == "no_refine" else "full")
    return TrainedModel(
        gen, refine, styles, _to_numpy(meta["mean"]), _to_numpy(meta["std"]), str(meta["variant"]),
        meta.get("config", {}), float(meta["fps"]), str(meta["neutral"]), int(meta["refine_window"]),
        int(meta["refine_hop"]), str(mode), float(meta.get("smooth_sigma_frames", 0.0)),
        {str(k): float(v) for k, v in meta.get("paces", {}).items()},
    )  # fmt: skip
