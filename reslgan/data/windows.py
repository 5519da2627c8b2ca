"""Where the windows of a clip start: the one rule shards, the refine net, the classifiers and metrics share.

Windows of ``window`` frames every ``stride`` frames, plus one flush with the clip's end so the last
frames are covered too. A clip shorter than one window has no windows (the data stage records it as
excluded), unless ``whole_if_short``: then the clip itself is its one window (start 0), which is what
inference and measuring want.
"""

from __future__ import annotations

import numpy as np


def window_starts(n_frames: int, window: int, stride: int, *, whole_if_short: bool = False) -> np.ndarray:
    """Start frames (int64) of the windows of an ``n_frames`` clip (see the module docstring)."""
    if window < 1 or stride < 1:
        raise ValueError(f"window and stride must be >= 1, got {window} and {stride}")
    if n_frames <= window:
        if n_frames == window or whole_if_short:
            return np.zeros(1, dtype=np.int64)
        return np.zeros(0, dtype=np.int64)
    starts = np.arange(0, n_frames - window + 1, stride, dtype=np.int64)
    if starts[-1] != n_frames - window:
        starts = np.append(starts, n_frames - window)
    return starts
