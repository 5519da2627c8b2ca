"""Configuration as data: the YAML files in ``reslgan/common/presets`` are the one description of every config key.

Each section is written once, as its defaults: ``workflow.yaml`` (the workflow's data, split, resources and batch
``stylize`` sections), ``default.yaml`` (the ``train`` section), ``evaluate.yaml`` (the ``evaluate`` section). A
default's type is its value's type (``40`` is an integer, ``0.1`` a number, ``[16, 16]`` an array of integers);
where the value does not say enough, a tag next to it does, so key, default and type stay on one line:

* ``!choice [linear, nearest]``: one of these strings, the first is the default;
* ``!spec {default: 40, type: [integer, "null"], minimum: 1}``: the default plus JSON-schema keywords (``type``
  given replaces the inferred one).

The workflow's JSON schema is generated from these files (``workflow_schema``; ``python -m reslgan.common.config``
writes workflow/schemas/config.schema.yaml), so it cannot drift from them. The named presets ``ci`` and ``paper`` are
overlays of the workflow config (``config/ci.yaml`` and ``config/paper.yaml`` link to them); their ``train``
section is also the training preset of that name. ``merge`` is the one merge rule: an unknown key is an error that
names the dotted key, so a typo never silently runs with a default. ``coerce`` types command-line values
(Snakemake passes nested ``--config`` values as strings) by the schema before validation.
"""

from __future__ import annotations

import copy
import re
import sys
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import yaml

PRESET_DIR = Path(__file__).resolve().parent / "presets"
SCHEMA_PATH = Path("workflow") / "schemas" / "config.schema.yaml"
PRESET_NAMES = ("default", "paper", "ci")  # default.yaml is the train defaults; paper/ci are workflow overlays


@dataclass(frozen=True)
class Spec:
    """A default with the JSON-schema keywords its value alone does not say (from a ``!choice``/``!spec`` tag)."""

    default: Any
    schema: dict


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader plus the two tags of the defaults files."""


def _choice(loader: yaml.SafeLoader, node: yaml.Node) -> Spec:
    values = loader.construct_sequence(node, deep=True)
    if not values or not all(isinstance(v, str) for v in values):
        raise yaml.constructor.ConstructorError(None, None, "!choice needs a list of strings", node.start_mark)
    return Spec(values[0], {"enum": list(values)})


def _spec(loader: yaml.SafeLoader, node: yaml.Node) -> Spec:
    data = loader.construct_mapping(node, deep=True)
    if "default" not in data:
        raise yaml.constructor.ConstructorError(None, None, "!spec needs a default", node.start_mark)
    default = data.pop("default")
    return Spec(default, data)


_Loader.add_constructor("!choice", _choice)
_Loader.add_constructor("!spec", _spec)


def merge(base: dict, override: dict, where: str = "", what: str = "config") -> dict:
    """``base`` with ``override``'s keys replacing its values (nested dicts key by key); unknown keys are an error.

    ``where`` is the dotted path of ``base`` (for messages), ``what`` names the config in them. An empty mapping in
    ``base`` is a free one (e.g. ``style_map: {}``): the override replaces it whole.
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
    try:
        data = yaml.load(path.read_text(), Loader=_Loader)  # noqa: S506 (a SafeLoader subclass)
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: {exc}".replace("\n", " ")) from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping")
    return data


def _values(data: Any) -> Any:
    if isinstance(data, Spec):
        return copy.deepcopy(data.default)
    if isinstance(data, dict):
        return {k: _values(v) for k, v in data.items()}
    if isinstance(data, list):
        return [_values(v) for v in data]
    return data


def preset_file(name: str) -> dict:
    """The values of ``reslgan/common/presets/<name>.yaml`` (tags replaced by their defaults; a fresh copy)."""
    return _values(_read(name))


def training_preset(name: str) -> dict:
    """The full training values of preset ``name``: ``default.yaml``, overlaid by ``<name>.yaml``'s ``train``."""
    if name not in PRESET_NAMES:
        raise ValueError(f"unknown training preset {name!r}; choose one of {', '.join(PRESET_NAMES)}")
    base = preset_file("default")
    if name == "default":
        return base
    overlay = preset_file(name).get("train") or {}
    overlay.pop("preset", None)
    return merge(base, overlay, "", "training config")


# ---- the schema, generated from the defaults ----------------------------------------------------------------------

_SCALARS = ((bool, "boolean"), (int, "integer"), (float, "number"), (str, "string"))


def _scalar_type(value: Any) -> str | None:
    for kind, name in _SCALARS:
        if isinstance(value, kind):
            return name
    return None


def _infer(value: Any, where: str) -> dict:
    """The schema a default's value implies (non-empty mappings are closed: unknown keys are errors)."""
    if isinstance(value, dict):
        if not value:
            return {"type": "object"}
        return {"type": "object", "additionalProperties": False,
                "properties": {k: _schema(v, f"{where}.{k}" if where else k) for k, v in value.items()}}  # fmt: skip
    if isinstance(value, list):
        out: dict = {"type": "array"}
        kinds = {_scalar_type(v) for v in value}
        if kinds == {"integer", "number"}:
            out["items"] = {"type": "number"}
        elif len(kinds) == 1 and None not in kinds:
            out["items"] = {"type": kinds.pop()}
        return out
    kind = _scalar_type(value)
    if kind is None:
        raise ValueError(f"config default {where!r} is {value!r}: give its type with a !spec tag in "
                         "reslgan/common/presets")
    return {"type": kind}


def _schema(node: Any, where: str) -> dict:
    if isinstance(node, Spec):
        out = {} if "type" in node.schema or "enum" in node.schema else _infer(node.default, where)
        out.update(copy.deepcopy(node.schema))
        return out
    return _infer(node, where)


def section_schema(name: str) -> dict:
    """The JSON schema of the section whose defaults are ``reslgan/common/presets/<name>.yaml``."""
    return _schema(_read(name), "")


def variant_names() -> tuple[str, ...]:
    """Every GAN variant ``reslgan/common/presets/variants.yaml`` defines, in file order."""
    return tuple(preset_file("variants"))


@cache
def _workflow_schema() -> dict:
    out = {"$schema": "https://json-schema.org/draft/2020-12/schema",
           "description": "reslgan workflow configuration. GENERATED by `python -m reslgan.common.config` from "
                          "reslgan/common/presets/{workflow,default,evaluate}.yaml: edit those, not this file",
           **section_schema("workflow")}  # fmt: skip
    props = out["properties"]
    train = section_schema("default")
    train["properties"] = {"preset": {"enum": list(PRESET_NAMES)}, **train["properties"]}
    train["description"] = ("training config: defaults in reslgan/common/presets/default.yaml, keys in "
                            "docs/training_config.md")
    props["train"] = train
    props["evaluate"] = {**section_schema("evaluate"),
                         "description": "defaults in reslgan/common/presets/evaluate.yaml"}  # fmt: skip
    variants = list(variant_names())
    props["variants"]["items"] = {"enum": variants}
    props["stylize"]["properties"]["variant"] = {"enum": variants}
    out["required"] = list(props)
    return out


def workflow_schema() -> dict:
    """The workflow config's JSON schema (a fresh copy), generated from the defaults files."""
    return copy.deepcopy(_workflow_schema())


def schema_text() -> str:
    """workflow/schemas/config.schema.yaml as ``python -m reslgan.common.config`` writes it."""
    head = ("# GENERATED by `python -m reslgan.common.config` from reslgan/common/presets/*.yaml; do not edit (tests "
            "check it).\n")
    return head + yaml.safe_dump(workflow_schema(), sort_keys=False, width=120)


# ---- command-line values, typed by the schema ---------------------------------------------------------------------

_INT = re.compile(r"[-+]?\d+")
_TRUE, _FALSE, _NULL = {"true", "yes", "on"}, {"false", "no", "off"}, {"null", "~", "none"}


def _types(schema: dict) -> set[str]:
    kind = schema.get("type")
    if kind is None:
        return set()
    return {kind} if isinstance(kind, str) else set(kind)


def _coerce_str(value: str, types: set[str]) -> Any:
    if "string" in types:
        return None if "null" in types and value.lower() in _NULL else value
    low = value.strip().lower()
    if "integer" in types and _INT.fullmatch(low):
        return int(low)
    if "number" in types:
        try:
            return float(low) if not _INT.fullmatch(low) else int(low)
        except ValueError:
            pass
    if "boolean" in types and low in _TRUE | _FALSE:
        return low in _TRUE
    if "null" in types and low in _NULL:
        return None
    return value


def coerce(value: Any, schema: dict) -> Any:
    """``value`` with strings turned into the integer, number, boolean or null the schema asks for there.

    Snakemake passes a nested ``--config "train={gan: {epochs: 3}}"`` as strings; this makes it mean the integer 3
    before validation. Strings the schema allows, and values of other kinds, are kept as they are.
    """
    if isinstance(value, str):
        return _coerce_str(value, _types(schema))
    if isinstance(value, dict):
        props = schema.get("properties", {})
        extra = schema.get("additionalProperties")
        return {k: coerce(v, props.get(k, extra if isinstance(extra, dict) else {})) for k, v in value.items()}
    if isinstance(value, list):
        return [coerce(v, schema.get("items", {})) for v in value]
    return value


def _where(error: Any) -> str:
    return ".".join(str(p) for p in error.absolute_path) or "(top level)"


def validate(cfg: dict, schema: dict | None = None, what: str = "config") -> None:
    """Raise a one-line ``ValueError`` naming the dotted key when ``cfg`` does not match the (workflow) schema."""
    import jsonschema  # installed with Snakemake; only the workflow and the tests validate

    validator = jsonschema.Draft202012Validator(schema or _workflow_schema())
    error = jsonschema.exceptions.best_match(validator.iter_errors(cfg))
    if error is None:
        return
    if error.validator == "additionalProperties" and isinstance(error.instance, dict):
        known = error.schema.get("properties", {})
        unknown = sorted(k for k in error.instance if k not in known)
        where = ".".join(str(p) for p in (*error.absolute_path, unknown[0]))
        raise ValueError(f"unknown {what} key {where!r} (known here: {', '.join(known)})")
    raise ValueError(f"{what} key {_where(error)}: {error.message}")


def workflow_config(cfg: dict) -> dict:
    """The workflow's full config: ``cfg`` (config.yaml, overlays, ``--config``) typed, over the defaults, checked.

    ``train`` and ``evaluate`` stay the user's overrides (their code merges them over their own defaults).
    """
    schema = _workflow_schema()
    typed = coerce(cfg, schema)
    out = merge(preset_file("workflow"), typed, "", "workflow config")
    validate(out, schema, "workflow config")
    return out


def main(argv: list[str] | None = None) -> int:
    """``python -m reslgan.common.config [--check]``: write (or check) workflow/schemas/config.schema.yaml."""
    args = sys.argv[1:] if argv is None else argv
    path = SCHEMA_PATH
    text = schema_text()
    if args == ["--check"]:
        if not path.exists() or path.read_text() != text:
            print(f"{path} is stale: run python -m reslgan.common.config", file=sys.stderr)
            return 1
        return 0
    from reslgan.common.atomic import write_text

    write_text(path, text)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
