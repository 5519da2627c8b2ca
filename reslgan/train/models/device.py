"""The device and CPU threads torch runs on (training and evaluation; inference needs neither)."""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager

import torch

DEVICE_ENV = "RESLGAN_DEVICE"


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
