"""The training stage: the torch networks (``models``), losses, batches, the one training loop, the refine-net
and GAN steps, checkpoints and ``add_style``; here, the training configuration: presets and variants (YAML
files in ``reslgan/common/presets``), and their validation. May import ``common``, ``mocap``, ``data`` and
``inference``, never ``evaluate`` or ``release``.

A training config is a plain dict (the ``train`` section of config.yaml) with sections ``refine``,
``generator``, ``discriminator``, ``gan`` and ``inference``; ``preset`` picks the base values
(``default``: ``reslgan/common/presets/default.yaml``; ``paper`` or ``ci``: the ``train`` section of
``reslgan/common/presets/<name>.yaml`` over it) and every other key overrides one of them. A GAN ``variant``
(``reslgan/common/presets/variants.yaml``) is one more set of overrides on top. Unknown keys are an error
naming the dotted key, so a typo never silently trains with a default. docs/training_config.md
explains every key.
"""

from __future__ import annotations

import copy
from functools import cache

from reslgan.common import config

PRESET_NAMES = config.PRESET_NAMES
#: ``reslgan add-style`` defaults (``reslgan.train.add_style``; here so the CLI's parser needs no torch).
ADD_STYLE_STEPS = 300
#: the embedding's (and D's row's) rate: 2e-2 beat 1e-2 for youthful on val, then on test (docs/results.md)
ADD_STYLE_LR = 2e-2
#: add-style's learning rate of the new posture row: 0 keeps it at the clips' offset (reslgan.train.add_style)
ADD_STYLE_POSTURE_LR = 0.0


class TrainingDivergedError(RuntimeError):
    """A loss became NaN or infinite; training stopped and the last good checkpoint was kept."""


def merge(base: dict, override: dict, where: str = "") -> dict:
    """``reslgan.common.config.merge`` for training configs (messages point at docs/training_config.md)."""
    try:
        return config.merge(base, override, where, "training config")
    except ValueError as exc:
        raise ValueError(f"{exc}; see docs/training_config.md") from None


@cache
def _preset(name: str) -> dict:
    try:
        return config.training_preset(name)
    except ValueError as exc:
        raise ValueError(f"{exc}; see docs/training_config.md") from None


def preset(name: str) -> dict:
    """The full values of a preset (a fresh copy)."""
    return copy.deepcopy(_preset(name))


def _variants() -> dict:
    return config.preset_file("variants")


def variant_names() -> tuple[str, ...]:
    """Every GAN variant ``reslgan/common/presets/variants.yaml`` defines, ``full`` first."""
    return config.variant_names()


def resolve_config(cfg: dict | None, variant: str | None = None) -> dict:
    """The full training config: the chosen preset's values overridden by ``cfg``'s keys, then by ``variant``'s."""
    cfg = dict(cfg or {})
    name = cfg.pop("preset", "default")
    out = merge(_preset(str(name)), cfg, "")
    if variant is not None:
        if variant not in _variants():
            raise ValueError(f"unknown variant {variant!r}; choose one of {', '.join(_variants())}")
        out = merge(out, _variants()[variant] or {}, f"variant {variant}")
    if out["gan"]["adversarial"] not in ("wgan-gp", "bce", "hinge"):
        raise ValueError(f"gan.adversarial must be wgan-gp, bce or hinge, got {out['gan']['adversarial']!r}")
    if out["gan"]["adversarial_on"] not in ("raw", "output"):
        raise ValueError(f"gan.adversarial_on must be raw or output, got {out['gan']['adversarial_on']!r}")
    for section in ("refine", "gan"):
        if out[section]["epochs"] is None and out[section]["max_steps"] is None:
            raise ValueError(f"{section}: set epochs or max_steps (both are null)")
    return {"preset": name, **out}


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
