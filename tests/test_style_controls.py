"""Steering the style: posture and dynamics strengths, body parts, a mix of styles (the bundled model, a real
Bandai walk).

Shares are measured on the exported motion (after IK and the foot fix) by ``reslgan.evaluate.controls``: each
joint's rotation change from the input, split into its clip mean (posture) and the rest (dynamics), each
projected on the same part of the default output's change (1.0: all of it); the legs' move relative to the hips
in world positions.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from reslgan.evaluate import controls
from reslgan.inference import shape, stylize
from reslgan.inference.options import REGIONS, StylizeOptions, part_weights
from reslgan.inference.streaming import Streamer
from reslgan.mocap.kinematics import inverse_kinematics
from reslgan.mocap.skeleton import CANONICAL_NAMES

FPS = 60.0
WALK = "styled/bandai2/dataset-2_walk_normal_001.bvh"


@pytest.fixture(scope="module")
def walk(shared_mocap: Path):
    model = stylize.load_model(None)
    return model, stylize.read_input(shared_mocap / WALK, FPS)[0].positions


@pytest.fixture(scope="module")
def control_table(walk) -> dict[str, dict]:
    model, positions = walk

    def produce(p: np.ndarray, style: str, options: StylizeOptions) -> stylize.StylizedClip:
        return stylize.stylize_clip(model, p, FPS, style, options)

    rows = controls.control_rows(produce, [positions], ["old"], lambda f: np.array([]), FPS)
    for r in rows:
        print(r)
    return {r["control"]: r for r in rows}


@pytest.mark.shared
def test_posture_and_dynamics_strengths_scale_their_own_part(control_table) -> None:
    full, p0, d0, half = (control_table[c] for c in ("full", "posture 0", "dynamics 0", "strength 0.5"))
    assert full["posture_kept"] == pytest.approx(1.0) and full["dynamics_kept"] == pytest.approx(1.0)
    assert p0["posture_kept"] <= 0.1 and p0["dynamics_kept"] >= 0.3
    assert d0["dynamics_kept"] <= 0.1 and 0.9 <= d0["posture_kept"] <= 1.1
    assert 0.35 <= half["posture_kept"] <= 0.65


@pytest.mark.shared
def test_parts_upper_keeps_the_legs(control_table) -> None:
    upper = control_table["parts upper"]
    assert upper["legs_m"] < 1e-4 and upper["upper_kept"] >= 0.8  # the legs keep the input's rotations exactly
    assert control_table["full"]["legs_m"] > 0.01  # the full style does move them
    assert "mix" not in control_table  # one style: no mix to read


def test_control_figures_of_a_known_change() -> None:
    assert controls.kept(np.full(6, 0.01), np.full(6, 0.02)) == pytest.approx(0.5)
    assert np.isnan(controls.kept(np.ones(63), np.zeros(63)))
    before = np.zeros((4, 21, 3))
    after = before.copy()
    after[:, 0] += 0.5  # the hips move, and the legs with them: no leg moved relative to the hips
    after[:, 1:9] += 0.5
    after[:, 3, 0] += np.array([0.01, -0.01, 0.01, -0.01])  # LeftFoot's x swings 1 cm
    assert controls.legs_move_m(before, after) == pytest.approx(0.01 / 8)


@pytest.mark.shared
def test_a_mix_of_one_style_is_that_style_and_a_blend_lies_between(walk) -> None:
    model, positions = walk
    old = stylize.stylize_clip(model, positions, FPS, "old").final
    assert np.array_equal(stylize.stylize_clip(model, positions, FPS, "old:1").final, old)
    tired = stylize.stylize_clip(model, positions, FPS, "tired").final
    mix = stylize.stylize_clip(model, positions, FPS, "old:0.5,tired:0.5").final
    to_old, to_tired = np.linalg.norm(mix - old, axis=-1).mean(), np.linalg.norm(mix - tired, axis=-1).mean()
    apart = np.linalg.norm(old - tired, axis=-1).mean()
    assert 0 < to_old < apart and 0 < to_tired < apart


def test_bad_controls_name_what_is_wrong() -> None:
    with pytest.raises(ValueError, match=r"unknown region 'tail'"):
        StylizeOptions(parts="tail")
    with pytest.raises(ValueError, match=r"regions .* or REGION=WEIGHT pairs, not both"):
        StylizeOptions(parts="upper,legs=0")
    with pytest.raises(ValueError, match=r"style strength must be in \[0, 2\]"):
        StylizeOptions(posture_strength=3.0)
    assert part_weights("legs=0,arms=0.5")[CANONICAL_NAMES.index("LeftArm")] == 0.5
    assert part_weights("legs=0")[CANONICAL_NAMES.index("Hips")] == 0.0
    model = stylize.load_model(None)
    with pytest.raises(ValueError, match=r"mix 'old:-1': weights must be >= 0"):
        model.style_weights("old:-1")
    with pytest.raises(ValueError, match=r"unknown style 'zombie'"):
        model.style_weights("old:0.5,zombie:0.5")
    assert np.allclose(model.style_weights("old:1,tired:3")[[model.styles.index("old"), model.styles.index("tired")]],
                       [0.25, 0.75])  # fmt: skip


@pytest.mark.shared
def test_a_stream_shapes_its_frames_against_its_running_posture(walk) -> None:
    model, positions = walk

    def streamed(**controls_given) -> np.ndarray:
        stream = Streamer(model, "old", **controls_given)
        frames = [f for p in positions for f in stream.push(p)] + stream.flush()
        assert [f.index for f in frames] == list(range(len(positions)))
        return np.stack([f.quats for f in frames])

    q_in = inverse_kinematics(positions)[0]
    full = streamed()
    upper = streamed(parts="upper")
    legs = [CANONICAL_NAMES.index(j) for j in REGIONS["legs"]]
    assert np.abs(np.abs(np.sum(upper[:, legs] * q_in[:, legs], axis=-1)) - 1).max() < 1e-9  # the input's, exactly
    assert not np.allclose(upper, full)
    half = len(positions) // 2  # past the first second the running posture has settled
    post_full, dyn_full = shape.change_vectors(q_in[half:], full[half:])
    post_still, dyn_still = shape.change_vectors(q_in[half:], streamed(dynamics_strength=0.0)[half:])
    post_flat, dyn_flat = shape.change_vectors(q_in[half:], streamed(posture_strength=0.0)[half:])
    print(f"stream, dynamics 0: dynamics {controls.kept(dyn_still, dyn_full):.3f}, posture "
          f"{controls.kept(post_still, post_full):.3f}; posture 0: posture {controls.kept(post_flat, post_full):.3f}")
    assert controls.kept(dyn_still, dyn_full) <= 0.1 and 0.8 <= controls.kept(post_still, post_full) <= 1.2
    assert controls.kept(post_flat, post_full) <= 0.2


def test_shaping_splits_a_known_change() -> None:
    from scipy.spatial.transform import Rotation

    t = np.linspace(0, 2 * np.pi, 41)[:-1]
    swing = Rotation.from_rotvec(np.stack([0.3 * np.sin(t), 0 * t, 0 * t], -1))
    sway = Rotation.from_rotvec(np.stack([0 * t, 0.1 * np.sin(2 * t), 0 * t], -1))  # zero-mean
    stoop = Rotation.from_rotvec([0.0, 0.0, 0.2])
    q_in = np.stack([swing.as_quat()] * 2, 1)  # (40, 2 joints, 4)
    q_out = np.stack([(swing * stoop * sway).as_quat()] * 2, 1)
    root_in = np.zeros((40, 3))
    root_out = root_in + np.array([0.0, -0.02, 0.0]) + np.stack([0 * t, 0.01 * np.sin(t), 0 * t], -1)

    def same(a: np.ndarray, b: np.ndarray) -> bool:  # the same rotations, either sign
        return bool(np.abs(np.abs(np.sum(a * b, axis=-1)) - 1).max() < 1e-9)

    q, root = shape.shaped_motion(q_in, root_in, q_out, root_out, 1.0, 1.0, np.ones(2))
    assert same(q, q_out) and np.allclose(root, root_out)
    q, root = shape.shaped_motion(q_in, root_in, q_out, root_out, 1.0, 0.0, np.ones(2))
    held = (Rotation.from_quat(q_in.reshape(-1, 4)).inv() * Rotation.from_quat(q.reshape(-1, 4))).as_rotvec()
    assert np.allclose(held, [0.0, 0.0, 0.2], atol=1e-3)  # the stoop held, the sway gone
    assert np.allclose(root, [0.0, -0.02, 0.0])
    q, root = shape.shaped_motion(q_in, root_in, q_out, root_out, 1.0, 1.0, np.array([0.0, 1.0]))
    assert same(q[:, 0], q_in[:, 0]) and same(q[:, 1], q_out[:, 1]) and np.allclose(root, 0.0)
    posture, dynamics = shape.change_vectors(q_in, q_out)
    assert np.allclose(posture, [0.0, 0.0, 0.2], atol=1e-3) and dynamics.shape == (40, 2, 3)
