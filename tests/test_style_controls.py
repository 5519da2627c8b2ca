"""Steering the style: posture and dynamics strengths, body parts, a mix of styles (the bundled model, a real
Bandai walk).

Shares are measured on the exported motion (after IK and the foot fix), in the 66-value features' facing-frame
local joint positions: the change from the input, split into its clip mean (posture) and the rest (dynamics),
each projected on the same part of the default output's change (1.0: all of it).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from reslgan.data import features
from reslgan.evaluate import controls
from reslgan.inference import stylize
from reslgan.inference.options import StylizeOptions, part_weights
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

    def produce(p: np.ndarray, style: str, options: StylizeOptions) -> np.ndarray:
        return stylize.stylize_clip(model, p, FPS, style, options).final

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
    assert upper["legs_m"] <= 0.01 and upper["upper_kept"] >= 0.8
    assert control_table["full"]["legs_m"] > 0.01  # the full style does move them
    assert "mix" not in control_table  # one style: no mix to read


def test_control_figures_of_a_known_change() -> None:
    before = np.zeros((4, features.N_FEATURES))
    after = before.copy()
    after[:, : features.N_POSE] = 0.02  # a 2 cm posture on every channel
    after[:, 3] += np.array([0.01, -0.01, 0.01, -0.01])  # LeftUpLeg's x swings 1 cm about it
    posture, dynamics = controls.pose_change(before, after)
    assert np.allclose(posture, 0.02) and np.allclose(dynamics[:, 3], [0.01, -0.01, 0.01, -0.01])
    assert controls.kept(posture * 0.5, posture) == pytest.approx(0.5)
    assert np.isnan(controls.kept(posture, np.zeros(63)))
    assert controls.legs_move_m(before, after) == pytest.approx(0.01 / 8)  # hips moved with the legs but one swing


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
