"""The output stage, written once: G's output M and the input I -> the stylised features a user gets.

``combine`` is array-generic (operators only), so training calls it on torch tensors (``models.refine.
refine_output``, ``GanTrainer.output``) and inference on numpy arrays (``engine``, ``streaming``): the refine
mode, the low-pass of the change, and the style strength are this code in both. ``denormalise`` then maps
back to feature units and puts the input's root channels back bit for bit when G keeps the root.

Refine modes: ``full`` R(M) (the paper); ``delta`` I + R(M) - R(I) (R refines only the change: where M = I the
output is exactly I, so the input's detail is never replaced by R's reconstruction of it); ``none`` M.
In ``delta`` and ``none`` modes the change from the input is low-passed (``smooth_sigma`` frames) last, so the
output differs from the input only by slow motion: a style is a change of posture and swing below ~5 Hz, and
frame-to-frame noise of 1 mm in the change alone adds ~7 m/s^2 of joint acceleration at 60 fps.
``strength`` scales the change last (0: the input exactly, 1: the model, up to 2).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from reslgan.data.features import ROOT
from reslgan.data.filters import gaussian_taps, output_radius, smooth

REFINE_MODES = ("full", "delta", "none")
#: Style strength: 0 is the input exactly, 1 the model's output, 2 twice its change.
STRENGTH_RANGE = (0.0, 2.0)


def check_strength(strength: float) -> float:
    """``strength`` as a float, or ValueError when it is outside ``STRENGTH_RANGE`` or not finite."""
    s = float(strength)
    if not (STRENGTH_RANGE[0] <= s <= STRENGTH_RANGE[1]):
        raise ValueError(f"style strength must be in [{STRENGTH_RANGE[0]:g}, {STRENGTH_RANGE[1]:g}], got {strength!r}")
    return s


def check_mode(mode: str) -> str:
    if mode not in REFINE_MODES:
        raise ValueError(f"unknown refine mode {mode!r}; choose one of {', '.join(REFINE_MODES)}")
    return mode


def refined_inputs(mode: str) -> tuple[str, ...]:
    """Which of ("motion", "neutral") R must see in ``mode``: callers batch those R calls themselves."""
    return {"full": ("motion",), "delta": ("motion", "neutral"), "none": ()}[check_mode(mode)]


def lowpass_taps(sigma: float) -> np.ndarray:
    """The change's low-pass taps (2r+1,) float64, r = ceil(3 sigma); sigma <= 0: no filter (one tap of 1)."""
    return gaussian_taps(sigma, output_radius(sigma)) if sigma > 0 else np.ones(1)


def apply_change(neutral: Any, change: Any, strength: float) -> Any:
    """The input plus the (strength-scaled) change."""
    return neutral + (change if strength == 1.0 else strength * change)


def change(mode: str, motion: Any, neutral: Any, r_motion: Any = None, r_neutral: Any = None) -> Any:
    """The change from the input ``neutral`` that ``mode`` makes of G's ``motion`` (before any low-pass):
    ``full``: R(M) - I, ``delta``: R(M) - R(I), ``none``: M - I. The one place the modes are spelled out: the
    engine, the stream (window by window) and training (through ``combine``) all call it."""
    if check_mode(mode) == "full":
        return r_motion - neutral
    return r_motion - r_neutral if mode == "delta" else motion - neutral


def combine(mode: str, motion: Any, neutral: Any, r_motion: Any = None, r_neutral: Any = None,
            lowpass: Callable[[Any], Any] | None = None, strength: float = 1.0) -> Any:
    """The stylised motion (normalised) of G's ``motion`` for input ``neutral``; ``r_motion``/``r_neutral`` are
    R's outputs where ``refined_inputs(mode)`` asks for them; ``lowpass`` filters the change along time (None:
    off; ``full`` is never low-passed). Works on numpy arrays and torch tensors alike."""
    if check_mode(mode) == "full":
        return r_motion if strength == 1.0 else apply_change(neutral, r_motion - neutral, strength)
    delta = change(mode, motion, neutral, r_motion, r_neutral)
    return apply_change(neutral, delta if lowpass is None else lowpass(delta), strength)


def lowpass_numpy(sigma: float) -> Callable[[np.ndarray], np.ndarray] | None:
    """``combine``'s ``lowpass`` for numpy (T, C) arrays (None when sigma is 0)."""
    if sigma <= 0:
        return None
    taps = lowpass_taps(sigma)
    return lambda change: smooth(change, taps, axis=-2)


def denormalise(out: np.ndarray, features: np.ndarray, mean: np.ndarray, std: np.ndarray,
                keep_root: bool) -> np.ndarray:
    """Feature units (float64) of normalised output ``out`` (..., 66); with ``keep_root`` the root channels are
    the raw input ``features``' own values, bit for bit (the path and speed are the input's exactly)."""
    y = np.asarray(out, dtype=np.float64) * std + mean
    if keep_root:
        y[..., ROOT] = features[..., ROOT]
    return y
