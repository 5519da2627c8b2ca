"""Training configuration: presets, validation of a user config against them, and device choice.

A training config is a plain dict (the ``train`` section of config.yaml) with sections ``refine``,
``generator``, ``discriminator``, ``gan`` and ``stylize``; ``preset`` picks the base values
(``default``, ``paper`` or ``ci``) and every other key overrides one of them. Unknown keys are an
error so a typo never silently trains with a default. docs/training_config.md explains every key.
"""

from __future__ import annotations

import copy
import os

import torch

VARIANTS = ("full", "no_recon", "no_refine")
DEVICE_ENV = "RESLGAN_DEVICE"


class TrainingDivergedError(RuntimeError):
    """A loss became NaN or infinite; training stopped and the last good checkpoint was kept."""


_DEFAULT: dict = {
    "fps": 60.0,
    "refine": {
        "channels": [128, 128],
        "kernel": 5,
        "pool": 2,
        "dropout": 0.1,
        "batch_size": 32,
        "lr": 1e-3,
        "epochs": 40,
        "max_steps": 1200,
        "val_every": 100,
        "checkpoint_every": 200,
        "keep_checkpoints": 2,
    },
    "generator": {"enc_hidden": 128, "hidden": 96, "transfer_layers": 2, "output_init_scale": 0.1},
    "discriminator": {"channels": 64, "kernel": 5, "layers": 2},
    "gan": {
        "batch_size": 32,
        "lr_g": 1e-4,
        "lr_d": 1e-4,
        "rmsprop_alpha": 0.99,
        "decay_start_epoch": 20,
        "lr_gamma": 0.97,
        "epochs": 1000,
        "max_steps": 1200,
        "d_steps": 1,
        "adversarial": "wgan-gp",
        "gp_weight": 10.0,
        "drift_weight": 1e-3,
        "weights": {
            "adversarial": 1.0,
            "refine": 5.0,
            "root_velocity": 5.0,
            "trajectory": 0.5,
            "bone_length": 1000.0,
            "joint_velocity": 0.5,
        },
        "neutral_style": "neutral",
        "min_windows_per_style": 8,
        "checkpoint_every": 250,
        "keep_checkpoints": 2,
    },
    "stylize": {"refine_window": None, "refine_hop": None},
}


def _paper() -> dict:
    cfg = copy.deepcopy(_DEFAULT)
    cfg["refine"].update(channels=[256, 256], dropout=0.2, lr=1e-5, epochs=300, max_steps=None,
                         val_every=1000, checkpoint_every=2000)  # fmt: skip
    cfg["generator"].update(enc_hidden=512, hidden=256)
    cfg["discriminator"].update(channels=256, layers=3)
    cfg["gan"].update(lr_g=1e-5, lr_d=1e-5, decay_start_epoch=200, lr_gamma=0.99, epochs=400, max_steps=None,
                      d_steps=5, checkpoint_every=2000)  # fmt: skip
    return cfg


def _ci() -> dict:
    cfg = copy.deepcopy(_DEFAULT)
    cfg["refine"].update(channels=[16, 16], batch_size=8, epochs=2, max_steps=10, val_every=5, checkpoint_every=5)
    cfg["generator"].update(enc_hidden=16, hidden=16)
    cfg["discriminator"].update(channels=16)
    cfg["gan"].update(batch_size=8, lr_g=1e-3, lr_d=1e-3, decay_start_epoch=1, epochs=2, max_steps=10,
                      checkpoint_every=5, min_windows_per_style=1)  # fmt: skip
    return cfg


PRESETS: dict[str, dict] = {"default": _DEFAULT, "paper": _paper(), "ci": _ci()}


def _merge(base: dict, override: dict, where: str) -> dict:
    out = copy.deepcopy(base)
    for key, value in override.items():
        path = f"{where}.{key}" if where else key
        if key not in base:
            raise ValueError(f"unknown training config key {path!r} (known here: {', '.join(sorted(base))}); "
                             "see docs/training_config.md")  # fmt: skip
        if isinstance(base[key], dict):
            if not isinstance(value, dict):
                raise ValueError(f"training config key {path!r} must be a mapping, got {value!r}")
            out[key] = _merge(base[key], value, path)
        else:
            out[key] = copy.deepcopy(value)
    return out


def resolve_config(cfg: dict | None) -> dict:
    """The full training config: the chosen preset's values overridden by ``cfg``'s keys."""
    cfg = dict(cfg or {})
    preset = cfg.pop("preset", "default")
    if preset not in PRESETS:
        raise ValueError(f"unknown training preset {preset!r}; choose one of {', '.join(PRESETS)}")
    out = _merge(PRESETS[preset], cfg, "")
    if out["gan"]["adversarial"] not in ("wgan-gp", "bce", "hinge"):
        raise ValueError(f"gan.adversarial must be wgan-gp, bce or hinge, got {out['gan']['adversarial']!r}")
    for section in ("refine", "gan"):
        if out[section]["epochs"] is None and out[section]["max_steps"] is None:
            raise ValueError(f"{section}: set epochs or max_steps (both are null)")
    return {"preset": preset, **out}


def total_steps(section: dict, steps_per_epoch: int) -> int:
    """Steps to train: ``epochs`` passes, capped by ``max_steps`` (either may be null)."""
    limits = []
    if section["epochs"] is not None:
        limits.append(int(section["epochs"]) * steps_per_epoch)
    if section["max_steps"] is not None:
        limits.append(int(section["max_steps"]))
    if not limits:
        raise ValueError("set epochs or max_steps (both are null)")
    return max(1, min(limits))


def resolve_device(device: str = "auto", threads: int | None = None) -> torch.device:
    """``auto``: the ``RESLGAN_DEVICE`` env var when set (Snakemake resources), else CUDA if present, else CPU.

    ``threads`` (the job's Snakemake threads) caps torch's CPU threads: two jobs on two cores each
    with the default thread count spin-wait on each other.
    """
    if threads:
        torch.set_num_threads(int(threads))
    if device == "auto":
        device = os.environ.get(DEVICE_ENV, "").strip() or ("cuda" if torch.cuda.is_available() else "cpu")
    dev = torch.device(device)
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise RuntimeError(f"device {device!r} requested (argument or {DEVICE_ENV}) but CUDA is not available")
    return dev
