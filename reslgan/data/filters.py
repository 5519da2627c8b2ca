"""Gaussian low-pass along time, in numpy: the one kernel that features, the output stage and the streamer use.

Why not scipy: the stylize path must run with numpy alone (Blender's bundled Python). ``gaussian_taps`` with
``radius = int(4 sigma + 0.5)`` and ``smooth`` with edge replication are ``scipy.ndimage.gaussian_filter1d``
(``mode="nearest"``, ``truncate=4``); a test holds them together.
"""

from __future__ import annotations

import math

import numpy as np


def scipy_radius(sigma: float, truncate: float = 4.0) -> int:
    """The kernel radius ``scipy.ndimage.gaussian_filter1d`` uses for ``sigma`` (in samples)."""
    return int(truncate * float(sigma) + 0.5)


def output_radius(sigma: float) -> int:
    """The kernel radius of the output stage's low-pass: ceil(3 sigma), at least 1."""
    return max(1, math.ceil(3.0 * float(sigma)))


def gaussian_taps(sigma: float, radius: int) -> np.ndarray:
    """Normalised Gaussian taps (2 radius + 1,) float64 for ``sigma`` samples."""
    t = np.arange(-radius, radius + 1, dtype=np.float64)
    k = np.exp(-0.5 * (t / float(sigma)) ** 2)
    return k / k.sum()


def smooth(x: np.ndarray, taps: np.ndarray, axis: int = 0) -> np.ndarray:
    """``x`` filtered with ``taps`` along ``axis``, edges replicated (a constant stays constant)."""
    x = np.moveaxis(np.asarray(x), axis, 0)
    r = len(taps) // 2
    if r == 0:
        return np.moveaxis(x * taps[0], 0, axis)
    n = x.shape[0]
    idx = np.clip(np.arange(-r, n + r), 0, n - 1)
    padded = x[idx]
    out = np.zeros_like(x, dtype=np.result_type(x.dtype, np.float32))
    for k, w in enumerate(taps):
        out += w * padded[k : k + n]
    return np.moveaxis(out, 0, axis)


def blend_weights(window: int) -> np.ndarray:
    """Positive tapered weights for overlap-add blending of windows (a Hann window without its zero ends)."""
    return np.hanning(window + 2)[1:-1]
