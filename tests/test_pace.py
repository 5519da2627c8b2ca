"""Pace: a uniform time-warp keeps the path's curve and the order of the steps."""

from __future__ import annotations

import numpy as np
import pytest

from reslgan.inference.pace import (
    arc_length_path_error,
    order_kept,
    pace_factor,
    style_paces,
    touchdown_order,
    touchdowns,
    warp,
)


def _walk(t: int = 241, fps: float = 60.0) -> np.ndarray:
    """Positions (T, 21, 3): every joint rides on a curved path at 1.2 m/s (the hips are joint 0)."""
    s = 1.2 * np.arange(t) / fps
    path = np.stack([0.3 * np.sin(s), np.full(t, 0.9), s], axis=1)
    return np.repeat(path[:, None, :], 21, axis=1) + np.linspace(0, 0.2, 21)[None, :, None]


def test_warp_plays_the_same_curve_slower_with_the_ends_kept() -> None:
    p = _walk()
    slow = warp(p, 0.5)
    assert slow.shape == (481, 21, 3)
    np.testing.assert_array_equal(slow[0], p[0])
    np.testing.assert_allclose(slow[-1], p[-1], atol=1e-12)
    np.testing.assert_allclose(slow[::2], p, atol=1e-12)  # every other frame is an input frame
    assert arc_length_path_error(p, slow) < 1e-4  # the same curve: well under 5 cm
    assert np.array_equal(warp(p, 1.0), p)
    shifted = p.copy()
    shifted[..., 0] += 0.05
    assert arc_length_path_error(p, shifted) == pytest.approx(0.05, abs=1e-9)


def test_touchdowns_are_listed_in_time_order_and_survive_a_warp() -> None:
    c = np.zeros((12, 4))
    c[2:5, 0] = 1  # left heel
    c[3:6, 1] = 1  # left toe: the same touch-down continues
    c[7:10, 3] = 1  # right toe
    c[11:, 0] = 1
    assert touchdown_order(c) == "LRL"
    slow = np.repeat(c, 2, axis=0)
    assert touchdown_order(slow) == "LRL"


def _steps(first: str, starts: list[int], frames: int, length: int = 20) -> np.ndarray:
    """Contacts (T, 4) of alternating steps: foot ``first`` lands at ``starts[0]``, the other at ``starts[1]``..."""
    c = np.zeros((frames, 4))
    for k, t in enumerate(starts):
        column = 0 if (k % 2 == 0) == (first == "L") else 2
        c[max(t, 0): t + length, column] = 1
    return c


def test_order_kept_compares_the_same_stretch_of_the_walk() -> None:
    fps = 60.0
    walk = _steps("L", [1, 31, 61, 91, 121, 151], 180)  # the first step lands at frame 1, the last 29 before the end
    assert touchdown_order(walk) == "LRLRLR"
    # the clip cut a frame earlier in the step: the left foot is down at frame 0, so it never "touches down"
    cut = _steps("L", [-3, 31, 61, 91, 121, 151], 180)
    assert touchdown_order(cut) == "RLRLR"
    assert order_kept(walk, cut, 1.0, fps)
    # played at half speed, the same steps: frame k of the slow clip is frame k / 2 of the input
    slow = np.repeat(walk, 2, axis=0)
    assert [t for t, _ in touchdowns(slow, 0.5)] == [1.0, 31.0, 61.0, 91.0, 121.0, 151.0]
    assert order_kept(walk, slow, 0.5, fps)
    # a right step in the middle of the walk that never lands (a hovering foot) is a change of order
    hover = walk.copy()
    hover[91:111, 2] = 0
    assert touchdown_order(hover) == "LRLR" and not order_kept(walk, hover, 1.0, fps)
    # so is a walk that starts on the other foot
    assert not order_kept(walk, _steps("R", [1, 31, 61, 91, 121, 151], 180), 1.0, fps)


def test_pace_words_numbers_and_errors() -> None:
    paces = {"old": 0.7}
    assert pace_factor("keep", "old", paces) == 1.0
    assert pace_factor("style", "old", paces) == 0.7
    assert pace_factor("style", "tired", paces) == 1.0
    assert pace_factor("0.8", "old", paces) == 0.8
    with pytest.raises(ValueError, match="--pace must be keep, style or a number"):
        pace_factor("slow", "old", paces)
    with pytest.raises(ValueError, match=r"--pace 9 is outside \[0.25, 4\]"):
        pace_factor(9, "old", paces)


def test_style_paces_are_walk_speed_ratios() -> None:
    w = np.zeros((5, 10, 66))
    w[:, :, 64] = np.array([1.2, 1.2, 0.84, 3.0, 0.6])[:, None]
    styles = np.array(["neutral", "neutral", "old", "old", "tired"])
    actions = np.array(["walk", "walk", "walk", "run", "run"])
    paces = style_paces(w, styles, actions, "neutral", ["old", "tired"])
    assert paces["old"] == pytest.approx(0.7)  # the run is not a walk: left out
    assert paces["tired"] == 1.0  # no walks: pace unknown, left alone
