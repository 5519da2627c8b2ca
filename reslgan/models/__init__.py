"""Res-LGAN networks, their model files and the device they run on, one concept per module:

* ``generator``, ``refine``, ``discriminator``: the torch networks (training);
* ``record``: the trained-model file (npz, pickle-free) and its typed, versioned ``ModelRecord`` (torch-free);
* ``torch_io``: torch views of model files (``save_trained``, torch-era files, the refine net's own file);
* ``device``: torch device and threads.

Inference (``reslgan.inference``) reads model files without torch. Names are re-exported here lazily, so
``import reslgan.models.record`` (or ``reslgan.inference``) never imports torch.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "Generator": "generator", "GeneratorConfig": "generator", "ResidualLSTMStack": "generator",
    "RefineConfig": "refine", "RefineNet": "refine", "refine_output": "refine", "refine_windowed": "refine",
    "REFINE_MODES": "refine", "Discriminator": "discriminator", "DiscriminatorConfig": "discriminator",
    "DEVICE_ENV": "device", "resolve_device": "device", "torch_threads": "device",
    "ModelRecord": "record", "load_model_file": "record", "save_model": "record",
    "GAN_FORMAT": "torch_io", "REFINE_FORMAT": "torch_io", "TrainedRefine": "torch_io", "convert_model": "torch_io",
    "load_refine": "torch_io", "load_torch_networks": "torch_io", "save_refine": "torch_io", "save_torch": "torch_io",
    "save_trained": "torch_io", "torch_networks": "torch_io",
    "STRENGTH_RANGE": "reslgan.inference.output", "check_strength": "reslgan.inference.output",
    "TrainedModel": "reslgan.inference.engine", "load_trained": "reslgan.inference.engine",
}  # fmt: skip
__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> object:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'reslgan.models' has no attribute {name!r}")
    full = module if module.startswith("reslgan.") else f"reslgan.models.{module}"
    return getattr(importlib.import_module(full), name)
