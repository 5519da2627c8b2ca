"""The README fits a screen, its links resolve, and its quick-start commands work as written (dry forms)."""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REPO, workflow_copy

README = REPO / "README.md"
SNAKEMAKE = Path(sys.executable).with_name("snakemake")


def _section(title: str) -> str:
    text = README.read_text()
    start = text.index(f"\n## {title}\n")
    end = text.find("\n## ", start + 1)
    return text[start : end if end > 0 else None]


def _commands(section: str, program: str) -> list[list[str]]:
    """The lines of the section's ``sh`` blocks that start with ``program``, split like a shell, comments off."""
    blocks = re.findall(r"```sh\n(.*?)```", section, re.S)
    lines = [line.split("  #")[0].strip() for block in blocks for line in block.splitlines()]
    return [shlex.split(line) for line in lines if line.startswith(program)]


def test_readme_fits_a_screen_and_links_resolve() -> None:
    lines = README.read_text().splitlines()
    assert len(lines) <= 180, len(lines)
    pages = [README, *sorted((REPO / "docs").glob("*.md"))]
    for page in pages:
        for target in re.findall(r"\]\(([^)#\s]+)\)", page.read_text()):
            if not target.startswith(("http://", "https://")):
                assert (page.parent / target).exists(), f"{page.relative_to(REPO)}: broken link {target}"
    linked = set(re.findall(r"\]\(docs/([\w.]+\.md)\)", README.read_text()))
    for name in ("results.md", "cluster.md", "benchmarks.md", "architecture.md", "data.md"):
        assert name in linked, f"README does not link docs/{name}"
    assert "reslgan/evaluate/goals.yaml" in README.read_text()


@pytest.mark.parametrize("target", ["eval", "test"])
def test_make_targets_of_the_quick_start_exist(target: str) -> None:
    assert ["make", target] in _commands(_section("Quick start"), "make")
    proc = subprocess.run(["make", "-n", target], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert ("snakemake -j2 results/eval" if target == "eval" else "pytest") in proc.stdout


def test_reslgan_commands_of_the_readme_answer_help() -> None:
    commands = _commands(_section("Quick start"), ".venv/bin/reslgan") + _commands(_section("Command line"), "reslgan")
    subs = sorted({c[1] for c in commands if len(c) > 1 and not c[1].startswith("-")})
    assert {"stylize", "inspect", "features", "judge"} <= set(subs)
    for args in [["--help"], *([s, "--help"] for s in subs)]:
        proc = subprocess.run([sys.executable, "-m", "reslgan", *args], capture_output=True, text=True, timeout=120,
                              cwd=REPO)  # fmt: skip
        assert proc.returncode == 0 and "usage:" in proc.stdout, (args, proc.stderr[-2000:])


@pytest.mark.slow
def test_snakemake_commands_of_the_quick_start_plan(tmp_path: Path) -> None:
    commands = _commands(_section("Quick start"), ".venv/bin/snakemake")
    assert len(commands) >= 4
    work = workflow_copy(tmp_path)
    env = {"PATH": f"{SNAKEMAKE.parent}:/usr/bin:/bin", "HOME": str(work)}
    for cmd in commands:
        if "config/shared.yaml" in cmd:
            continue  # planning from the 944 real files takes minutes; tests/test_workflow.py runs that overlay
        proc = subprocess.run([str(SNAKEMAKE), "-n", *cmd[1:]], cwd=work, capture_output=True, text=True,
                              timeout=300, env=env)  # fmt: skip
        assert proc.returncode == 0, (cmd, proc.stdout[-2000:], proc.stderr[-3000:])
        assert re.search(r"^total\s+\d+$", proc.stdout + proc.stderr, re.M), cmd


def test_the_version_is_the_changelogs_newest_entry() -> None:
    import tomllib

    import reslgan

    version = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["version"]
    headings = re.findall(r"^## \[(\d+\.\d+\.\d+)\]", (REPO / "CHANGELOG.md").read_text(), re.M)
    assert headings and headings[0] == version == reslgan.__version__
