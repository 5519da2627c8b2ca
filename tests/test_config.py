"""Config as data: the defaults files are the one description; the schema is generated from them; typos and wrong
types are errors everywhere; command-line strings are typed by the schema."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from snakemake.cli import parse_config

from reslgan.common import config
from reslgan.train import preset, resolve_config, variant_names

REPO = Path(__file__).resolve().parents[1]


def _data_keys(data: dict, prefix: str = "") -> set[str]:
    out = set()
    for key, value in data.items():
        out.add(prefix + key)
        if isinstance(value, dict) and value:
            out |= _data_keys(value, prefix + key + ".")
    return out


def _schema_keys(schema: dict, prefix: str = "") -> set[str]:
    out = set()
    for key, sub in schema.get("properties", {}).items():
        out.add(prefix + key)
        out |= _schema_keys(sub, prefix + key + ".")
    return out


def test_committed_schema_is_the_generated_one() -> None:
    """workflow/schemas/config.schema.yaml is `python -m reslgan.common.config`'s output, not a hand-kept copy."""
    assert (REPO / config.SCHEMA_PATH).read_text() == config.schema_text()
    schema = config.workflow_schema()
    assert _schema_keys(schema["properties"]["train"]) == _data_keys(preset("default")) | {"preset"}
    assert _schema_keys(schema["properties"]["evaluate"]) == _data_keys(config.preset_file("evaluate"))
    assert schema["properties"]["variants"]["items"]["enum"] == list(variant_names())
    refine = schema["properties"]["train"]["properties"]["refine"]["properties"]
    assert refine["channels"] == {"type": "array", "items": {"type": "integer"}}  # inferred from [128, 128]
    assert refine["dropout"] == {"type": "number"} and refine["kernel"] == {"type": "integer"}
    assert refine["upsample"] == {"enum": ["linear", "nearest"]}  # !choice: the first is the default
    assert refine["epochs"] == {"type": ["integer", "null"], "minimum": 1}
    assert preset("default")["refine"]["upsample"] == "linear"


def test_defaults_need_a_type_where_the_value_gives_none(monkeypatch, tmp_path: Path) -> None:
    (tmp_path / "bad.yaml").write_text("a: 1\nb: null\n")
    monkeypatch.setattr(config, "PRESET_DIR", tmp_path)
    config._read.cache_clear()
    try:
        with pytest.raises(ValueError, match=r"config default 'b' is None: give its type with a !spec tag"):
            config.section_schema("bad")
    finally:
        config._read.cache_clear()


def test_presets_exist_once_as_workflow_overlays() -> None:
    """config/ci.yaml and config/paper.yaml are the presets' files; every overlay validates; presets fill every key."""
    for name in ("ci", "paper"):
        assert (REPO / "config" / f"{name}.yaml").samefile(config.PRESET_DIR / f"{name}.yaml")
        assert _data_keys(preset(name)) == _data_keys(preset("default")), name
    assert preset("ci")["refine"]["channels"] == [16, 16] and preset("paper")["gan"]["d_steps"] == 5
    assert preset("paper")["gan"]["ema_decay"] == preset("default")["gan"]["ema_decay"]  # untouched keys: default
    user = yaml.safe_load((REPO / "config.yaml").read_text())
    for overlay in sorted((REPO / "config").glob("*.yaml")):
        cfg = config.workflow_config({**user, **yaml.safe_load(overlay.read_text())})
        resolve_config({**cfg["train"], "fps": cfg["fps"]})  # its train section resolves too
    ci = config.workflow_config({**user, **config.preset_file("ci")})
    assert ci["source"] == "synthetic" and ci["windows"]["length"] == 60 and ci["download"]["retries"] == 4
    assert resolve_config(ci["train"])["refine"] == preset("ci")["refine"]


def test_nested_command_line_overrides_are_typed_by_the_schema() -> None:
    """Snakemake parses nested --config values as strings; they mean the schema's integers, numbers, nulls."""
    raw = parse_config(["train={gan: {epochs: 3, lr_g: 5e-4, max_steps: null}, generator: {keep_root: false}}",
                        "styles=null", "evaluate={split: val, max_clips: 2}"])  # fmt: skip
    assert raw["train"]["gan"]["epochs"] == "3"  # what Snakemake hands over
    cfg = config.workflow_config(raw)
    assert cfg["train"]["gan"] == {"epochs": 3, "lr_g": 5e-4, "max_steps": None}
    assert type(cfg["train"]["gan"]["epochs"]) is int and cfg["train"]["generator"]["keep_root"] is False
    assert cfg["styles"] is None and cfg["evaluate"] == {"split": "val", "max_clips": 2}
    assert resolve_config(cfg["train"])["gan"]["epochs"] == 3
    # strings stay strings where the schema asks for one (a style called "3", a trial id)
    typed = config.workflow_config(parse_config(["stylize={styles: [3], variant: no_recon}"]))
    assert typed["stylize"]["styles"] == ["3"] and typed["stylize"]["variant"] == "no_recon"
    with pytest.raises(ValueError, match=r"workflow config key train\.gan\.epochs: 'three' is not of type"):
        config.workflow_config(parse_config(["train={gan: {epochs: three}}"]))
    with pytest.raises(ValueError, match=r"workflow config key train\.gan\.ema_decay: 1 is greater than or equal"):
        config.workflow_config(parse_config(["train={gan: {ema_decay: 1}}"]))


def test_variants_only_override_known_keys_and_typos_are_named() -> None:
    for variant in variant_names():
        resolve_config({"preset": "ci"}, variant)  # raises on an unknown key in variants.yaml
    with pytest.raises(ValueError, match=r"unknown training config key 'generator\.keep_roots'"):
        resolve_config({"generator": {"keep_roots": True}})
    with pytest.raises(ValueError, match=r"unknown evaluate config key 'evaluate\.split_name'"):
        from reslgan.evaluate.run import resolve_config as evaluate_config

        evaluate_config({"split_name": "val"})
    with pytest.raises(ValueError, match=r"unknown workflow config key 'train\.refine\.kernal' \(known here: chan"):
        config.workflow_config({"train": {"refine": {"kernal": 3}}})
    with pytest.raises(ValueError, match=r"unknown workflow config key 'windows\.lenght'"):
        config.workflow_config({"windows": {"lenght": 3}})
    with pytest.raises(ValueError, match=r"workflow config key source: 'cmuu' is not one of"):
        config.workflow_config({"source": "cmuu"})
