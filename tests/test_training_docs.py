"""docs/training_config.md cannot drift from the presets: every key table's default, paper and ci columns equal
``reslgan.train.resolve_config`` of that preset, and every variant the page names exists."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest
import yaml

from reslgan.train import resolve_config

DOC = Path(__file__).resolve().parents[1] / "docs" / "training_config.md"
PRESETS = ("default", "paper", "ci")


def _tables() -> list[tuple[str | None, str, list[str]]]:
    """(section or None for the top level, dotted key, [default, paper, ci] cells) of every key table."""
    rows, section, in_table = [], None, False
    for line in DOC.read_text().splitlines():
        heading = re.match(r"^## (?:`(\w+)`|Top level)", line)
        if heading:
            section, in_table = heading.group(1), False
        elif line.startswith("| key | default | paper | ci |"):
            in_table = True
        elif in_table and line.startswith("| `"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            rows.append((section, cells[0].strip("`"), cells[1:4]))
        elif not line.startswith("|"):
            in_table = False
    return rows


def _value(cell: str) -> object:
    text = cell.replace("`", "").strip()
    try:
        return float(text)
    except ValueError:
        return yaml.safe_load(text)


def _same(doc: object, actual: object) -> bool:
    if isinstance(actual, bool) or actual is None:
        return doc == actual
    if isinstance(actual, (int, float)) and isinstance(doc, (int, float)):
        return math.isclose(float(doc), float(actual), rel_tol=1e-9)
    if isinstance(actual, (list, tuple)):
        return isinstance(doc, list) and len(doc) == len(actual) and all(map(_same, doc, actual))
    return str(doc) == str(actual)


def test_the_key_tables_are_the_presets() -> None:
    rows = _tables()
    assert len(rows) > 60  # the page's tables were found
    configs = {name: resolve_config({"preset": name}) for name in PRESETS}
    wrong = []
    for section, key, cells in rows:
        for name, cell in zip(PRESETS, cells, strict=True):
            if section is None and key == "preset":
                continue
            node = configs[name] if section is None else configs[name][section]
            for part in key.split("."):
                node = node[part]
            if not _same(_value(cell), node):
                wrong.append(f"{section}.{key} ({name}): the page says {cell}, the preset {node!r}")
    assert wrong == []


@pytest.mark.parametrize("variant", sorted(set(re.findall(r"variant `(\w+)`", DOC.read_text()))))
def test_every_variant_the_page_names_exists(variant: str) -> None:
    resolve_config({}, variant)


def test_every_module_path_the_docs_name_exists() -> None:
    """Each ``reslgan.x.y`` a page names imports (a module, or a name in one), and each ``reslgan/...`` path is
    there, so a move or a rename cannot leave a page pointing at nothing."""
    import importlib

    repo = DOC.parents[1]
    pages = [repo / "README.md", repo / "CHANGELOG.md", *sorted((repo / "docs").glob("*.md"))]
    missing = []
    for page in pages:
        text = page.read_text()
        if page.name == "CHANGELOG.md":  # older entries name what was there then: only the newest entry counts
            text = text.split("\n## [")[1]
        for dotted in sorted(set(re.findall(r"\breslgan(?:\.[a-z_][a-z_0-9]*)+", text))):
            parts = dotted.split(".")
            for k in range(len(parts), 0, -1):
                try:
                    node = importlib.import_module(".".join(parts[:k]))
                except ImportError:
                    continue
                try:
                    for attr in parts[k:]:
                        node = getattr(node, attr)
                except AttributeError:
                    missing.append(f"{page.name}: {dotted}")
                break
            else:
                missing.append(f"{page.name}: {dotted}")
        for path in sorted(set(re.findall(r"\breslgan/[\w/.*-]*[\w*]", text))):
            if not list(repo.glob(path)):
                missing.append(f"{page.name}: {path}")
    assert missing == []
