"""Configuration as data: the YAML preset files in ``reslgan/presets`` and the one merge rule for them.

Training presets and variants (``default.yaml``, ``paper.yaml``, ``ci.yaml``, ``variants.yaml``) and the
evaluation defaults (``evaluate.yaml``) are plain YAML, not Python; a user's config section overrides
them key by key with ``merge``, and an unknown key is an error that names the dotted key, so a typo
never silently runs with a default. The workflow's JSON schema (workflow/schemas) checks the same keys
before any job starts.
"""

from __future__ import annotations

import copy
from functools import cache
from pathlib import Path

import yaml

PRESET_DIR = Path(__file__).resolve().parent / "presets"


def merge(base: dict, override: dict, where: str = "", what: str = "config") -> dict:
    """``base`` with ``override``'s keys replacing its values (nested dicts key by key); unknown keys are an error.

    ``where`` is the dotted path of ``base`` (for messages), ``what`` names the config in them.
    """
    out = copy.deepcopy(base)
    for key, value in override.items():
        path = f"{where}.{key}" if where else key
        if key not in base:
            raise ValueError(f"unknown {what} key {path!r} (known here: {', '.join(sorted(base))})")
        if isinstance(base[key], dict) and base[key]:
            if not isinstance(value, dict):
                raise ValueError(f"{what} key {path!r} must be a mapping, got {value!r}")
            out[key] = merge(base[key], value, path, what)
        else:
            out[key] = copy.deepcopy(value)
    return out


@cache
def _read(name: str) -> dict:
    path = PRESET_DIR / f"{name}.yaml"
    data = yaml.safe_load(path.read_text())
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping")
    return data


def preset_file(name: str) -> dict:
    """The contents of ``reslgan/presets/<name>.yaml`` (a fresh copy)."""
    return copy.deepcopy(_read(name))
