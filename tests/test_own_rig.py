"""The stylised motion written on the input's own rig (``reslgan.mocap.own_rig``, ``reslgan stylize``'s default).

On real files of six rigs (CMU MB-2010 with its T-pose frame, Bandai 22 joints with 6 channels each, iClone CC
from RL_BoneRoot and from CC_Base_Hip with relative root channels, m21, Daz), with the bundled model, and on
the rigs written by tests/test_rigs.py (Mixamo with fingers, CMU 3ds Max, BioVision): the file keeps the input's
hierarchy, OFFSETs, CHANNELS and frame time, the joints the map does not reach keep their rotations, and read
back onto the canonical skeleton it is the canonical output.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_rigs import RIGS as WRITTEN_RIGS
from test_rigs import _write

import reslgan
from reslgan import cli
from reslgan.data import features
from reslgan.inference import stylize
from reslgan.inference.options import StylizeOptions
from reslgan.mocap import bvh, retarget
from reslgan.mocap.kinematics import forward_kinematics, motion_positions
from reslgan.mocap.own_rig import rig_roles
from reslgan.mocap.rotations import euler_to_quat, quat_multiply, quat_to_euler

FPS = 60.0
REAL_RIGS = {
    "cmu_mb2010_31j": "cmu/mb2010/12_01.bvh",
    "bandai_22j": "styled/bandai2/dataset-2_walk_normal_001.bvh",
    "iclone_cc_base": "cmu/iclone_cc/002_01.bvh",
    "iclone_cc_base from its hip": "cmu/iclone_cc/003_01.bvh",
    "cmu_m21": "styled/bfa_m21/DEPRESSED.bvh",
    "cmu_daz_friendly": "cmu/daz/85_02.bvh",
}


@pytest.fixture(scope="module")
def model():
    return stylize.load_model(None)  # the bundled model: what a user gets


def _same_rig(out: reslgan.mocap.motion.Motion, source: reslgan.mocap.motion.Motion) -> None:
    """The written rig is the input's: names, parents, OFFSETs and End Sites (6 decimals), CHANNELS, frame time."""
    assert out.skeleton.names == source.skeleton.names
    np.testing.assert_array_equal(out.skeleton.parents, source.skeleton.parents)
    np.testing.assert_allclose(out.skeleton.offsets, source.skeleton.offsets, atol=5e-7)
    assert out.skeleton.end_sites.keys() == source.skeleton.end_sites.keys()
    assert out.channels == source.channels and out.rotation_orders == source.rotation_orders
    assert out.fps == pytest.approx(source.fps, rel=1e-6)


def _errors(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    err = np.linalg.norm(a - b, axis=-1)
    return float(err.mean()), float(np.percentile(err, 95))


@pytest.mark.shared
@pytest.mark.parametrize("rig", list(REAL_RIGS))
def test_real_rig_written_back_on_itself(model, shared_mocap: Path, tmp_path: Path, rig: str) -> None:
    src = shared_mocap / REAL_RIGS[rig]
    own, canonical = tmp_path / "own.bvh", tmp_path / "canonical.bvh"
    report = stylize.stylize_file(None, "old", src, own, model=model)
    stylize.stylize_file(None, "old", src, canonical, options=StylizeOptions(rig="canonical"), model=model)
    target = stylize.read_input(src, FPS)[0]
    source, out = target.rig.motion, bvh.read(own)
    _same_rig(out, source)
    assert out.n_frames == source.n_frames == report.frames  # the input's frames (a T-pose frame 0 left out)
    assert report.rig == "own" and report.joints == len(source.skeleton) and "own rig" in report.summary()

    roles = rig_roles(source, target.rig.joint_map)
    kept = roles.drivers < 0
    assert kept.any()
    assert np.abs(out.euler[:, kept] - source.euler[:, kept]).max() <= 1e-6  # exactly the input's (6 decimals)

    back = retarget.load_canonical(own, "auto", FPS).positions
    expected = motion_positions(bvh.read(canonical))
    assert back.shape == expected.shape
    mean, p95 = _errors(back, expected)
    assert mean <= 0.015 and p95 <= 0.04, (mean, p95)
    hips = np.linalg.norm(back[:, 0, [0, 2]] - target.positions[:, 0, [0, 2]], axis=-1)
    assert hips.max() <= 0.05  # the input's path, in the rig's own units and axes
    skating = features.skating(back, FPS)[0]
    assert skating <= features.skating(expected, FPS)[0] + 0.03  # 30 fps rigs read back by slerp: within 0.03


@pytest.mark.parametrize("rig_name", ["mixamo", "cmu_3dsmax", "biovision_19j"])
def test_written_rigs_keep_fingers_and_proportions(model, tmp_path: Path, rig_name: str) -> None:
    """Rigs of other libraries (Mixamo with fingers, 3ds Max, BioVision), every offset scaled 0.8-1.25 and every
    unmapped joint rotating: the fingers and extra joints keep their own rotations exactly."""
    src = _write(tmp_path, WRITTEN_RIGS[rig_name](), jitter=3)
    own, canonical = tmp_path / "own.bvh", tmp_path / "canonical.bvh"
    stylize.stylize_file(None, "tired", src, own, model=model)
    stylize.stylize_file(None, "tired", src, canonical, options=StylizeOptions(rig="canonical"), model=model)
    source, out = bvh.read(src), bvh.read(own)
    _same_rig(out, source)
    assert out.n_frames == source.n_frames
    roles = rig_roles(source, retarget.resolve_skeleton("auto", source.skeleton)[1])
    kept = roles.drivers < 0
    assert kept.sum() >= (20 if rig_name == "mixamo" else 1)  # Mixamo's fingers; BioVision keeps only End joints
    assert np.abs(out.euler[:, kept] - source.euler[:, kept]).max() <= 1e-6
    back = retarget.load_canonical(own, "auto", FPS).positions
    expected = motion_positions(bvh.read(canonical))
    n = min(len(back), len(expected))
    mean, p95 = _errors(back[:n], expected[:n])
    assert mean <= 0.015 and p95 <= 0.04, (mean, p95)


@pytest.mark.shared
def test_z_up_rig_through_a_joint_map_stays_z_up(model, shared_mocap: Path) -> None:
    """A Z-up copy of a real clip through a joint map (the retarget turns it Y-up) is written back Z-up: turned
    back, it is the Y-up clip's own-rig output. Also the in-memory API, ``reslgan.stylize_motion``."""
    motion = retarget.drop_tpose_frame(bvh.read(shared_mocap / REAL_RIGS["cmu_mb2010_31j"]))
    turn = np.array([np.sin(np.pi / 4), 0.0, 0.0, np.cos(np.pi / 4)])  # +90 degrees about X: Y up -> Z up
    matrix = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # the same turn
    order = motion.rotation_orders[0]
    z_up = reslgan.mocap.motion.Motion(**{**motion.__dict__})
    z_up.euler = motion.euler.copy()
    z_up.translations = motion.translations.copy()
    z_up.euler[:, 0] = quat_to_euler(quat_multiply(turn, euler_to_quat(motion.euler[:, 0], order)), order)
    z_up.translations[:, 0] = motion.translations[:, 0] @ matrix.T
    joint_map = retarget.FAMILIES["cmu_mb2010_31j"]
    out_z = reslgan.stylize_motion(z_up, "old", model=model, skeleton=joint_map)
    out_y = reslgan.stylize_motion(motion, "old", model=model)
    pos_z = forward_kinematics(out_z.skeleton, out_z.rotations(), out_z.translations)[0]
    pos_y = forward_kinematics(out_y.skeleton, out_y.rotations(), out_y.translations)[0]
    up = pos_z[:, out_z.skeleton.index("Head")] - pos_z[:, 0]
    assert np.all(up[:, 2] > 3 * np.abs(up[:, 1]))  # still Z-up: the head above the hips along Z
    np.testing.assert_allclose(pos_z @ matrix, pos_y, atol=1e-6)  # turned back


@pytest.mark.shared
def test_pace_and_frame_rate_on_the_own_rig(model, shared_mocap: Path, tmp_path: Path) -> None:
    src = shared_mocap / REAL_RIGS["cmu_mb2010_31j"]
    slow, canonical = tmp_path / "slow.bvh", tmp_path / "slow_canonical.bvh"
    stylize.stylize_file(None, "old", src, slow, options=StylizeOptions(pace=0.8), model=model)
    stylize.stylize_file(None, "old", src, canonical, options=StylizeOptions(pace=0.8, rig="canonical"), model=model)
    expected = motion_positions(bvh.read(canonical))
    out = bvh.read(slow)
    assert out.fps == pytest.approx(120.0, rel=1e-5) and out.n_frames == 2 * (len(expected) - 1) + 1
    mean, p95 = _errors(retarget.load_canonical(slow, "auto", FPS).positions, expected)
    assert mean <= 0.015 and p95 <= 0.04
    at_30 = tmp_path / "at_30.bvh"
    stylize.stylize_file(None, "old", src, at_30, options=StylizeOptions(fps=30), model=model)
    assert bvh.read(at_30).fps == pytest.approx(30.0) and bvh.read(at_30).skeleton.names == out.skeleton.names


@pytest.mark.shared
def test_python_api_writes_what_the_cli_writes(shared_mocap: Path, tmp_path: Path) -> None:
    src = shared_mocap / REAL_RIGS["bandai_22j"]
    assert cli.main(["stylize", "--style", "old", str(src), "-o", str(tmp_path / "cli.bvh")]) == 0
    report = reslgan.stylize(src, "old", tmp_path / "api.bvh")
    assert report.output == str(tmp_path / "api.bvh") and 0.9 <= report.contacts_kept <= 1.0
    assert (tmp_path / "api.bvh").read_bytes() == (tmp_path / "cli.bvh").read_bytes()
    in_memory = reslgan.stylize_motion(bvh.read(src), "old")
    assert bvh.dumps(in_memory) == (tmp_path / "cli.bvh").read_text()
    with pytest.raises(ValueError, match="unknown rig 'mine': use own or canonical"):
        reslgan.stylize(src, "old", tmp_path / "x.bvh", rig="mine")
    assert not (tmp_path / "x.bvh").exists()


@pytest.mark.shared
def test_inspect_says_how_the_rig_is_written_back(shared_mocap: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["inspect", str(shared_mocap / REAL_RIGS["bandai_22j"])]) == 0
    out = capsys.readouterr().out
    assert "  mapped: Hips=Hips, LeftUpLeg=UpperLeg_L," in out and "LeftHandIndex1=Hand_L/end" in out
    assert "  collapsed chains: Shoulder_L (turns with Spine1), Shoulder_R (turns with Spine1)" in out
    assert "  kept as they are (4): joint_Root, Head, Toes_L, Toes_R" in out
    assert "  path carried by: Hips" in out


@pytest.mark.shared
def test_streamed_frames_on_the_own_rig(model, shared_mocap: Path) -> None:
    """A stream's frames on the input's rig (``stream_on_own_rig``) are what the file path writes for the same
    canonical frames, and read back onto the canonical skeleton they are the streamed frames."""
    from reslgan.inference.streaming import Streamer, stream_on_own_rig
    from reslgan.mocap.own_rig import on_own_rig

    target = stylize.read_input(shared_mocap / REAL_RIGS["cmu_mb2010_31j"], FPS)[0]
    stream = Streamer(model, "old")
    frames = [f for frame in target.positions[:200] for f in stream.push(frame)] + stream.flush()
    assert [f.index for f in frames] == list(range(200))
    on_rig = stream_on_own_rig(target, frames, FPS)
    _same_rig(reslgan.mocap.motion.Motion(**{**on_rig.__dict__, "fps": target.rig.motion.fps}), target.rig.motion)
    quats, root = np.stack([f.quats for f in frames]), np.stack([f.root for f in frames])
    offline = on_own_rig(target, quats, root, target.positions[:200], FPS, out_fps=FPS)
    np.testing.assert_allclose(on_rig.euler, offline.euler, atol=1e-9)
    back = retarget.retarget(on_rig, fps=FPS).positions
    assert np.abs(back - np.stack([f.positions for f in frames])).max() < 1e-6
