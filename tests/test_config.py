"""Config as data: the schema describes exactly the keys of the preset files, and typos are errors everywhere."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from reslgan import config
from reslgan.train import preset, resolve_config, variant_names

SCHEMA = Path(__file__).resolve().parents[1] / "workflow" / "schemas" / "config.schema.yaml"


def _keys(schema: dict, prefix: str = "") -> set[str]:
    out = set()
    for key, sub in schema.get("properties", {}).items():
        out.add(prefix + key)
        if sub.get("type") == "object" and "properties" in sub:
            out |= _keys(sub, prefix + key + ".")
    return out


def _data_keys(data: dict, prefix: str = "") -> set[str]:
    out = set()
    for key, value in data.items():
        out.add(prefix + key)
        if isinstance(value, dict) and value:
            out |= _data_keys(value, prefix + key + ".")
    return out


def test_schema_lists_exactly_the_preset_keys() -> None:
    schema = yaml.safe_load(SCHEMA.read_text())["properties"]
    assert schema["train"]["additionalProperties"] is False and schema["evaluate"]["additionalProperties"] is False
    assert _keys(schema["train"]) == _data_keys(preset("default")) | {"preset"}
    assert _keys(schema["evaluate"]) == _data_keys(config.preset_file("evaluate"))
    assert set(schema["variants"]["items"]["enum"]) == set(variant_names())
    for name in ("paper", "ci"):  # every preset has the same keys as default
        assert _data_keys(preset(name)) == _data_keys(preset("default")), name


def test_variants_only_override_known_keys_and_typos_are_named() -> None:
    for variant in variant_names():
        resolve_config({"preset": "ci"}, variant)  # raises on an unknown key in variants.yaml
    with pytest.raises(ValueError, match=r"unknown training config key 'generator\.keep_roots'"):
        resolve_config({"generator": {"keep_roots": True}})
    with pytest.raises(ValueError, match=r"unknown evaluate config key 'evaluate\.split_name'"):
        from reslgan.evaluate.run import resolve_config as evaluate_config

        evaluate_config({"split_name": "val"})
