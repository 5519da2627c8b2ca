"""The model that ships: ``model.npz`` beside this file, what stylize uses when no model file is given.

Why in the package: a user who installs reslgan can stylize a file at once, without a training run. The file is
an ordinary model file (``reslgan.inference.model_file``, pickle-free npz) whose release record says where it
came from (``reslgan.release`` writes it; the workflow target ``results/release/model.npz`` makes it and
``make bundle-model`` copies it here).
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

#: The bundled model file's name inside this package.
BUNDLED_NAME = "model.npz"
#: The workflow target that makes a release model file.
RELEASE_TARGET = "results/release/model.npz"


def bundled_model() -> Path:
    """The bundled model file's path; FileNotFoundError saying what to do when this install has none."""
    path = Path(str(resources.files("reslgan.inference").joinpath(BUNDLED_NAME)))
    if not path.is_file():
        raise FileNotFoundError(f"{path}: this reslgan install has no bundled model; give a model file with "
                                f"--model FILE, or make one: snakemake -j2 {RELEASE_TARGET} and make bundle-model")
    return path


def resolve_model(path: str | os.PathLike | None) -> Path:
    """``path`` itself, or the bundled model when it is None: the one place a missing ``--model`` is resolved."""
    return bundled_model() if path is None else Path(path)


def release_record(path: str | os.PathLike | None = None) -> dict:
    """The release record of a model file (default: the bundled one); {} for a file that is not a release."""
    from reslgan.inference.model_file import load_model_file

    record = load_model_file(resolve_model(path))[0]
    return dict(record.extra.get("release", {}))
