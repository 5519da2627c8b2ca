"""The single-file CLI, run as a user would: `python -m reslgan ...` in a subprocess."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from reslgan.mocap import bvh, kinematics
from reslgan.mocap.skeleton import CANONICAL

TWELVE_01 = "cmu/mb2010/12_01.bvh"
BANDAI = "styled/bandai2/dataset-2_walk_exhausted_001.bvh"


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "reslgan", *args], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize(
    "command", ["inspect", "features", "reconstruct", "download", "synth", "stylize", "judge", "convert-model"]
)
def test_every_subcommand_has_help(command: str) -> None:
    proc = _run(command, "--help")
    assert proc.returncode == 0 and "usage: reslgan " + command in proc.stdout
    assert len(proc.stdout.splitlines()) > 3


def test_inspect_real_file(shared_mocap: Path) -> None:
    proc = _run("inspect", str(shared_mocap / TWELVE_01))
    assert proc.returncode == 0, proc.stderr
    assert "joints:   31" in proc.stdout and "frames:   524" in proc.stdout
    assert "skeleton: cmu_mb2010_31j" in proc.stdout and "fps:      120" in proc.stdout


@pytest.mark.parametrize(
    ("text", "line", "phrase"),
    [
        ("", None, "empty"),
        ("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Xposition Yposition Zposition\n}\n"
         "MOTION\nFrames: 2\nFrame Time: 0.1\n0 0 0\n0 0\n", 11, ""),
        ("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Xposition Yposition Wposition\n}\n", 5, ""),
    ],
)  # fmt: skip
def test_bad_input_is_one_line_and_exit_2(tmp_path: Path, text: str, line: int | None, phrase: str) -> None:
    path = tmp_path / "bad.bvh"
    path.write_text(text)
    proc = _run("inspect", str(path))
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    prefix = f"error: {path}:{line}:" if line else f"error: {path}"
    assert lines[0].startswith(prefix), lines[0]
    assert phrase in lines[0].lower()


def test_missing_file_is_one_line(tmp_path: Path) -> None:
    proc = _run("features", str(tmp_path / "nope.bvh"), "-o", str(tmp_path / "x.npz"))
    assert proc.returncode == 2 and proc.stderr.startswith("error: ") and len(proc.stderr.splitlines()) == 1
    assert not (tmp_path / "x.npz").exists()


@pytest.mark.parametrize("relpath", [TWELVE_01, BANDAI])
def test_features_then_reconstruct_round_trip(tmp_path: Path, shared_mocap: Path, relpath: str) -> None:
    npz, out = tmp_path / "f.npz", tmp_path / "out.bvh"
    proc = _run("features", str(shared_mocap / relpath), "-o", str(npz))
    assert proc.returncode == 0, proc.stderr
    data = np.load(npz)
    t = data["features"].shape[0]
    assert data["features"].shape == (t, 66) and data["features"].dtype == np.float32
    assert data["positions"].shape == (t, 21, 3) and data["contacts"].shape == (t, 4)
    assert list(data["joint_names"]) == list(CANONICAL.names) and float(data["fps"]) == 60.0
    np.testing.assert_array_equal(data["parents"], CANONICAL.parents)

    proc = _run("reconstruct", str(npz), "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    motion = bvh.read(out)
    assert motion.n_frames == t and motion.skeleton.names == CANONICAL.names
    positions = kinematics.motion_positions(motion)
    error_mm = 1000 * np.abs(positions - data["positions"]).max()
    assert error_mm < 1.0, f"reconstructed BVH is {error_mm:.3f} mm off"
    bones = np.linalg.norm(positions[:, 1:] - positions[:, CANONICAL.parents[1:]], axis=-1)
    np.testing.assert_allclose(bones, np.broadcast_to(CANONICAL.bone_lengths()[1:], bones.shape), atol=1e-5)


def test_reconstruct_rejects_other_npz(tmp_path: Path) -> None:
    np.savez(tmp_path / "x.npz", other=np.zeros(3))
    proc = _run("reconstruct", str(tmp_path / "x.npz"), "-o", str(tmp_path / "o.bvh"))
    assert proc.returncode == 2 and "not a features file" in proc.stderr
    assert not (tmp_path / "o.bvh").exists()


def test_stylize_cli_on_real_file(tmp_path: Path, shared_mocap: Path, tiny_model: Path) -> None:
    proc = _run("stylize", "--model", str(tiny_model), "--list-styles")
    assert proc.returncode == 0 and proc.stdout.split() == ["old", "tired"]
    out = tmp_path / "tired.bvh"
    proc = _run("stylize", "--model", str(tiny_model), "--style", "tired", str(shared_mocap / TWELVE_01),
                "-o", str(out), "--preview", str(tmp_path / "p.gif"), "--rig", "canonical")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    motion = bvh.read(out)
    assert motion.n_frames == 262 and motion.skeleton.names == CANONICAL.names
    positions = kinematics.motion_positions(motion)
    bones = np.linalg.norm(positions[:, 1:] - positions[:, CANONICAL.parents[1:]], axis=-1)
    np.testing.assert_allclose(bones, np.broadcast_to(CANONICAL.bone_lengths()[1:], bones.shape), atol=1e-5)
    assert (tmp_path / "p.gif").stat().st_size > 10_000


@pytest.mark.parametrize("case", ["style", "model", "bvh"])
def test_stylize_cli_bad_input_is_one_line(tmp_path: Path, shared_mocap: Path, tiny_model: Path, case: str) -> None:
    model, style, source = str(tiny_model), "tired", str(shared_mocap / TWELVE_01)
    if case == "style":
        style, expect = "zombie", "unknown style 'zombie'"
    elif case == "model":
        (tmp_path / "m.pt").write_bytes(b"not a model")
        model, expect = str(tmp_path / "m.pt"), str(tmp_path / "m.pt")
    else:
        (tmp_path / "b.bvh").write_text("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n")
        source, expect = str(tmp_path / "b.bvh"), f"{tmp_path / 'b.bvh'}:"
    proc = _run("stylize", "--model", model, "--style", style, source, "-o", str(tmp_path / "o.bvh"))
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert proc.stderr.startswith("error: ") and expect in proc.stderr
    assert not (tmp_path / "o.bvh").exists()


@pytest.mark.shared
def test_a_full_disk_names_the_file_and_leaves_nothing(tmp_path: Path, shared_mocap: Path, monkeypatch,
                                                        capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    import errno

    from reslgan.cli import main

    def full(rows: np.ndarray) -> str:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(bvh, "_format_rows", full)
    out = tmp_path / "old.bvh"
    assert main(["stylize", "--style", "old", str(shared_mocap / TWELVE_01), "-o", str(out)]) == 2
    assert capsys.readouterr().err == f"error: {out}: No space left on device\n"
    assert list(tmp_path.iterdir()) == []  # neither the file nor a temporary
