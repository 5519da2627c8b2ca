"""Does a stylised turn still turn: the trunk's lean into the curve and where the body faces, against the input's.

Why: stylization keeps the input's root path exactly, so a turn can only be lost in the body. A walker leans into
a curve (real turns here lean about 1 degree on average towards its inside) and faces along it; an output whose
trunk leans out of the curve, or whose hips and shoulders face elsewhere, reads as another motion to a viewer and
to a judge, whatever its root does. These are per-frame figures on world positions (T, 21, 3):

* lean: the angle of the trunk (Hips to Neck1) from the vertical towards the character's left (its facing frame's
  +X), in degrees; on a turn it is signed by the input's turning direction, so + is into the curve;
* heading: the body's facing (``features.facing_directions``: hips and shoulders), and the output's difference from
  the input's, in degrees; the heading error is that of the pelvis and of the chest, each on its own, averaged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from reslgan.data import features as feat
from reslgan.data.filters import gaussian_taps, scipy_radius, smooth
from reslgan.mocap.skeleton import CANONICAL

_HIPS, _NECK = CANONICAL.index("Hips"), CANONICAL.index("Neck1")
_HIP_JOINTS = (CANONICAL.index("LeftUpLeg"), CANONICAL.index("RightUpLeg"))
_SHOULDER_JOINTS = (CANONICAL.index("LeftArm"), CANONICAL.index("RightArm"))
#: A frame is on a curve where the input's smoothed heading turns faster than this (degrees per second): a real
#: 90-degree walking turn here takes about 2 s (45 deg/s); straight walking sways by under 10 deg/s.
TURNING_MIN_DEG_S = 20.0
#: Smoothing of the turning rate before the threshold (seconds): one step, so the stride's sway averages out.
TURNING_SIGMA_S = 0.25


def headings(positions: np.ndarray, fps: float) -> np.ndarray:
    """The body's heading (T,) in radians, unwrapped (``features.headings``: hips and shoulders together)."""
    return np.unwrap(feat.headings(positions, fps))


def part_headings(positions: np.ndarray, fps: float) -> np.ndarray:
    """Where the pelvis and where the chest face (T, 2), radians, unwrapped: each from its own across-vector (hips,
    shoulders) with the features' facing smoothing. Why both: a body can keep their average and twist them apart."""
    p = np.asarray(positions, dtype=np.float64)
    out = []
    for left, right in (_HIP_JOINTS, _SHOULDER_JOINTS):
        across = p[:, left] - p[:, right]
        out.append(np.unwrap(np.arctan2(-across[:, 2], across[:, 0])))  # facing = across x up = (-a_z, 0, a_x)
    return smooth(np.stack(out, axis=1), feat.facing_taps(fps), axis=0)


def lateral_lean_deg(positions: np.ndarray, fps: float) -> np.ndarray:
    """The trunk's lean (T,) towards the character's left, in degrees from the vertical (the module docstring)."""
    p = np.asarray(positions, dtype=np.float64)
    h = headings(p, fps)
    trunk = p[:, _NECK] - p[:, _HIPS]
    left = trunk[:, 0] * np.cos(h) - trunk[:, 2] * np.sin(h)  # the facing frame's +X is (cos h, 0, -sin h)
    return np.degrees(np.arctan2(left, trunk[:, 1]))


def turning_rate_deg_s(positions: np.ndarray, fps: float) -> np.ndarray:
    """The heading's rate of change (T,), degrees per second (+: to the left), smoothed over ``TURNING_SIGMA_S``."""
    h = headings(positions, fps)
    if len(h) < 2:
        return np.zeros(len(h))
    sigma = TURNING_SIGMA_S * float(fps)
    return np.degrees(smooth(np.gradient(h), gaussian_taps(sigma, scipy_radius(sigma))) * float(fps))


@dataclass(frozen=True)
class TurnTrace:
    """Per-frame lean and heading of an input and its output (the report's plot of one turn)."""

    lean_in: np.ndarray  # (T,) degrees towards the character's left
    lean_out: np.ndarray
    heading_in: np.ndarray  # (T,) degrees, unwrapped, from the input's first frame
    heading_out: np.ndarray
    turning: np.ndarray  # (T,) the input's turning direction on a curve: +1 left, -1 right, 0 straight


def trace(reference: np.ndarray, output: np.ndarray, fps: float) -> TurnTrace:
    """Lean and heading of ``reference`` (the input) and ``output`` (T, 21, 3), frame by frame."""
    ref, out = np.asarray(reference, np.float64), np.asarray(output, np.float64)
    if ref.shape != out.shape:
        raise ValueError(f"compared clips must have the same shape, got {ref.shape} and {out.shape}")
    rate = turning_rate_deg_s(ref, fps)
    turning = np.where(np.abs(rate) >= TURNING_MIN_DEG_S, np.sign(rate), 0.0)
    h_in, h_out = np.degrees(headings(ref, fps)), np.degrees(headings(out, fps))
    return TurnTrace(lateral_lean_deg(ref, fps), lateral_lean_deg(out, fps), h_in - h_in[0], h_out - h_in[0],
                     turning)  # fmt: skip


def turn_figures(reference: np.ndarray, output: np.ndarray, fps: float) -> dict[str, float]:
    """Per output: the input's and the output's mean lean into the curve over the input's turning frames
    (``lean_in_deg``, ``lean_out_deg``; NaN where the input does not turn), and the mean absolute difference of where
    the pelvis and the chest face from the input's, over all frames and both (``heading_err_deg``)."""
    t = trace(reference, output, fps)
    on = t.turning != 0
    lean_in = float(np.mean(t.lean_in[on] * t.turning[on])) if on.any() else math.nan
    lean_out = float(np.mean(t.lean_out[on] * t.turning[on])) if on.any() else math.nan
    diff = feat.wrap_angle(part_headings(output, fps) - part_headings(reference, fps))
    return {"lean_in_deg": lean_in, "lean_out_deg": lean_out, "heading_err_deg": float(np.degrees(np.abs(diff)).mean())}
