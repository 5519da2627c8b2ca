"""Shared fixtures: the real mocap folder beside the repository (skipped with a reason when absent)."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_MOCAP = REPO.parent / "shared" / "mocap"


@pytest.fixture(scope="session")
def shared_mocap() -> Path:
    """Path to ../shared/mocap; skips the test when it is not there (a user's machine)."""
    if not (SHARED_MOCAP / "MANIFEST.tsv").is_file():
        pytest.skip(f"real mocap data not found at {SHARED_MOCAP} (only present in the dev/CI sandbox)")
    return SHARED_MOCAP


@pytest.fixture(scope="session")
def shared_manifest(shared_mocap: Path) -> list[dict[str, str]]:
    """Rows of ../shared/mocap/MANIFEST.tsv as dicts (relpath, skeleton, fps, style, action, ...)."""
    with open(shared_mocap / "MANIFEST.tsv", newline="") as fh:
        return list(csv.DictReader(fh, delimiter="\t"))
