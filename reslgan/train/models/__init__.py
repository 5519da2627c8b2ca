"""Res-LGAN's torch networks for training, and the device they run on, one concept per module:

* ``generator``, ``refine``, ``discriminator``: the torch networks;
* ``torch_io``: torch views of model files (``save_trained``, torch-era files, the refine net's own file);
* ``device``: torch device and threads.

The model file itself (npz, pickle-free, ``ModelRecord``) is ``reslgan.inference.model_file``: inference reads it
without torch. Names are re-exported here lazily, so importing this package imports no torch until one is used.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "Generator": "generator", "GeneratorConfig": "generator", "ResidualLSTMStack": "generator",
    "RefineConfig": "refine", "RefineNet": "refine", "refine_output": "refine", "refine_windowed": "refine",
    "REFINE_MODES": "refine", "Discriminator": "discriminator", "DiscriminatorConfig": "discriminator",
    "DEVICE_ENV": "device", "resolve_device": "device", "torch_threads": "device",
    "ModelRecord": "reslgan.inference.model_file", "load_model_file": "reslgan.inference.model_file",
    "save_model": "reslgan.inference.model_file",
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
        raise AttributeError(f"module 'reslgan.train.models' has no attribute {name!r}")
    full = module if module.startswith("reslgan.") else f"reslgan.train.models.{module}"
    return getattr(importlib.import_module(full), name)
