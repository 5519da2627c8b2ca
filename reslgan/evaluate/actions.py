"""What a window of motion shows: the action labels the action judge is trained on and CRA is scored against.

Why per window: a clip labelled ``turn`` walks straight before and after its turn (on the shared data a quarter
of the turn clips' 2-s windows turn by less than 15 degrees), and a ``walk`` may curve. A judge trained on the
clip's label would learn that straight walking is sometimes a turn, and could not tell left from right at all.
So the walks and turns are labelled by what each window's root does, which stylization keeps exactly:

* ``turn-left`` / ``turn-right``: the heading turns by at least ``TURN_MIN_DEG`` over the window (left: the
  heading grows, the character's left is +X of its facing frame);
* ``walk``: it turns by at most ``STRAIGHT_MAX_DEG``;
* ``""`` (not scored): in between, neither clearly a walk nor clearly a turn: no judge is trained or scored on it.

Every other action (run, dash, walk-back, sidesteps ...) keeps its clip's label. ``ACTION_CLASSES`` are the
classes the evaluation reports apart, each against its own goal.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from reslgan.data.features import TURN

#: Actions labelled by each window's own turning (the clip's label says walk or turn, the window says which).
TURNABLE_ACTIONS = ("walk", "turn")
TURN_MIN_DEG = 30.0
STRAIGHT_MAX_DEG = 15.0
#: The actions the report and the verdict give CRA for, each on its own.
ACTION_CLASSES = ("walk", "turn-left", "turn-right", "run")


def window_turns_deg(windows: np.ndarray, fps: float) -> np.ndarray:
    """Each window's net heading change (N,) in degrees, from its turning-velocity channel (unnormalised features
    (N, W, 66); the last frame's velocity repeats the one before and moves nothing, so it is left out)."""
    w = np.asarray(windows, dtype=np.float64)
    if w.ndim != 3:
        raise ValueError(f"windows must be (N, W, 66), got {w.shape}")
    return np.degrees(w[:, :-1, TURN].sum(axis=1) / float(fps))


def window_actions(clip_actions: Sequence[str] | np.ndarray, windows: np.ndarray, fps: float) -> np.ndarray:
    """The action label (N,) of each window (N, W, 66) of clips labelled ``clip_actions`` (N,): see the module
    docstring; ``""`` marks a window that is not scored."""
    actions = np.asarray(clip_actions).astype(str)
    if len(actions) != len(windows):
        raise ValueError(f"{len(actions)} clip actions for {len(windows)} windows")
    turns = window_turns_deg(windows, fps) if len(actions) else np.zeros(0)
    out = actions.astype(object)
    turnable = np.isin(actions, TURNABLE_ACTIONS)
    out[turnable] = ""
    out[turnable & (np.abs(turns) <= STRAIGHT_MAX_DEG)] = "walk"
    out[turnable & (turns >= TURN_MIN_DEG)] = "turn-left"
    out[turnable & (turns <= -TURN_MIN_DEG)] = "turn-right"
    return out.astype(str)
