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
from reslgan.inference import stylize
from reslgan.inference.options import REGIONS, StylizeOptions, part_weights
from reslgan.mocap.skeleton import CANONICAL_NAMES

FPS = 60.0
WALK = "styled/bandai2/dataset-2_walk_normal_001.bvh"


@pytest.fixture(scope="module")
def walk(shared_mocap: Path):
    model = stylize.load_model(None)
    return model, stylize.read_input(shared_mocap / WALK, FPS)[0].positions


def _parts(model, positions, style: str, options: StylizeOptions) -> tuple[np.ndarray, np.ndarray]:
    """(posture (63,), dynamics (T, 63)) of the exported output's change from the input."""
    out = stylize.stylize_clip(model, positions, FPS, style, options).final
    change = (features.encode(out, FPS) - features.encode(positions, FPS))[:, : features.N_POSE]
    mean = change.mean(axis=0)
    return mean, change - mean


def _share(part: np.ndarray, full: np.ndarray) -> float:
    return float(np.sum(part * full) / np.sum(full * full))


@pytest.mark.shared
def test_posture_and_dynamics_strengths_scale_their_own_part(walk) -> None:
    model, positions = walk
    posture, dynamics = _parts(model, positions, "old", StylizeOptions())
    p0 = _parts(model, positions, "old", StylizeOptions(posture_strength=0.0))
    d0 = _parts(model, positions, "old", StylizeOptions(dynamics_strength=0.0))
    half = _parts(model, positions, "old", StylizeOptions(strength=0.5))
    print(f"posture 0: posture {_share(p0[0], posture):.3f}, dynamics {_share(p0[1], dynamics):.3f}; dynamics 0: "
          f"posture {_share(d0[0], posture):.3f}, dynamics {_share(d0[1], dynamics):.3f}; strength 0.5: posture "
          f"{_share(half[0], posture):.3f}")  # fmt: skip
    assert _share(p0[0], posture) <= 0.1 and _share(p0[1], dynamics) >= 0.3
    assert _share(d0[1], dynamics) <= 0.1 and 0.9 <= _share(d0[0], posture) <= 1.1
    assert 0.35 <= _share(half[0], posture) <= 0.65


@pytest.mark.shared
def test_parts_upper_keeps_the_legs(walk) -> None:
    model, positions = walk
    full = stylize.stylize_clip(model, positions, FPS, "old", StylizeOptions()).final
    upper = stylize.stylize_clip(model, positions, FPS, "old", StylizeOptions(parts="upper")).final
    legs = [CANONICAL_NAMES.index(j) for j in REGIONS["legs"][1:]]
    top = [CANONICAL_NAMES.index(j) for j in REGIONS["upper"]]

    def local(p: np.ndarray, joints: list[int]) -> np.ndarray:  # relative to the hips
        return p[:, joints] - p[:, :1]

    moved = np.linalg.norm(local(upper, legs) - local(positions, legs), axis=-1).mean()
    kept = _share(local(upper, top) - local(positions, top), local(full, top) - local(positions, top))
    print(f"--parts upper: legs move {moved * 100:.2f} cm from the input's (relative to the hips), upper body "
          f"{kept:.2f} of the full change")  # fmt: skip
    assert moved <= 0.01 and kept >= 0.8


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
