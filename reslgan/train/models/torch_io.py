"""Torch networks of a model file, the torch-era file formats, and the refine net's own file (training side).

The GAN model file itself is ``reslgan.inference.model_file`` (npz, torch-free); here are the torch views of it:
``save_trained`` (training writes the file from its modules), ``torch_networks`` (the file's G and R as torch
modules, for tests and evaluation helpers that need gradients), ``read_legacy`` / ``convert_model`` for the
earlier ``torch.save`` format, and the pretrained refine net's file (``refine.pt``: training-only).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from reslgan.common.atomic import atomic_output
from reslgan.inference.model_file import LEGACY_GAN_FORMAT, Adaptation, ModelRecord, load_model_file, save_model
from reslgan.train.models.generator import Generator, GeneratorConfig
from reslgan.train.models.refine import RefineConfig, RefineNet

REFINE_FORMAT = "reslgan-refine-v1"
GAN_FORMAT = LEGACY_GAN_FORMAT


def save_torch(obj: object, path: str | Path) -> Path:
    """``torch.save`` to a temporary name beside ``path``, then rename (no half-written file)."""
    with atomic_output(path) as tmp:
        torch.save(obj, tmp)
    return Path(path)


def _state(module: torch.nn.Module) -> dict[str, np.ndarray]:
    return {k: v.detach().cpu().numpy() for k, v in module.state_dict().items()}


def save_trained(path: str | Path, generator: Generator, refine: RefineNet, meta: dict,
                 discriminator: torch.nn.Module | None = None, neutral: np.ndarray | None = None,
                 contacts: np.ndarray | None = None, actions: np.ndarray | None = None) -> Path:  # fmt: skip
    """The GAN model file (``reslgan.inference.model_file``, npz) of trained modules and the training's ``meta``; with
    ``discriminator`` and the ``neutral`` windows (their ``contacts`` and ``actions``) also what add-style needs."""
    adaptation = None
    if discriminator is not None and neutral is not None:
        adaptation = Adaptation(_state(discriminator), neutral, contacts, actions)
    return save_model(path, ModelRecord.from_meta(meta), _state(generator), _state(refine), adaptation)


def torch_networks(record: ModelRecord, gen: dict, ref: dict) -> tuple[Generator, RefineNet]:
    """G and R of a model file's weights as torch modules in eval mode on the CPU."""
    g = Generator(len(record.styles), GeneratorConfig(**record.generator_config))
    state = {k: torch.as_tensor(v) for k, v in gen.items()}
    state.setdefault("posture_prior", g.posture_prior)  # files written before the prior: a zero prior
    g.load_state_dict(state)
    r = RefineNet(RefineConfig(**record.refine_config))
    r.load_state_dict({k: torch.as_tensor(v) for k, v in ref.items()})
    return g.eval(), r.eval()


def load_torch_networks(path: str | Path) -> tuple[ModelRecord, Generator, RefineNet]:
    """A model file's record and its G and R as torch modules."""
    record, gen, ref = load_model_file(path)
    return (record, *torch_networks(record, gen, ref))


def _load(path: Path, fmt: str) -> dict:
    try:
        obj = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: model file not found") from None
    except Exception as exc:  # a truncated or foreign file
        raise ValueError(f"{path}: not a readable reslgan model file (neither npz nor torch.save: "
                         f"{type(exc).__name__}: {exc})") from exc  # fmt: skip
    if not isinstance(obj, dict) or obj.get("format") != fmt:
        got = obj.get("format") if isinstance(obj, dict) else type(obj).__name__
        raise ValueError(f"{path}: expected a {fmt!r} model file, found {got!r}")
    return obj


def read_legacy(path: str | Path) -> tuple[ModelRecord, dict[str, np.ndarray], dict[str, np.ndarray]]:
    """(record, generator weights, refine weights) of a torch-era GAN file (``weights_only`` load)."""
    obj = _load(Path(path), GAN_FORMAT)
    meta = {k: (v.numpy() if isinstance(v, torch.Tensor) else v) for k, v in obj["meta"].items()}
    gen = {k: v.numpy() for k, v in obj["generator"].items()}
    record = ModelRecord.from_meta(meta)
    gen.setdefault("posture_prior", np.zeros((len(record.styles), _n_out(record)), np.float32))
    return record, gen, {k: v.numpy() for k, v in obj["refine"].items()}


def _n_out(record: ModelRecord) -> int:
    cfg = GeneratorConfig(**record.generator_config)
    return cfg.n_features - 3 if cfg.keep_root else cfg.n_features


def convert_model(old: str | Path, new: str | Path) -> Path:
    """Rewrite a torch-era GAN model file as the npz model file (same weights, same record)."""
    record, gen, ref = read_legacy(old)
    return save_model(new, record, gen, ref)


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
    """Rebuild a refine net from its file (``weights_only`` load), in eval mode on the CPU."""
    obj = _load(Path(path), REFINE_FORMAT)
    meta = obj["meta"]
    refine = RefineNet(RefineConfig(**meta["refine_config"]))
    refine.load_state_dict(obj["refine"])
    refine.eval()
    f32 = lambda x: np.asarray(x.numpy() if isinstance(x, torch.Tensor) else x, dtype=np.float32)  # noqa: E731
    return TrainedRefine(refine, f32(meta["mean"]), f32(meta["std"]), float(meta["fps"]), int(meta["window"]),
                         meta.get("config", {}), list(meta.get("styles", [])))  # fmt: skip
