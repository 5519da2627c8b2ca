"""Pace: play a clip faster or slower as a whole, so the path is the same curve and the steps the same steps.

Why: some styles walk at their own pace (real old walks here move at about two thirds of neutral speed).
With the input's velocities kept (the paper's promise, and the default ``keep``), such a style can change only
the posture. ``reslgan stylize --pace style`` plays the stylised clip uniformly at the style's pace relative to
neutral, measured on its training walks and stored in the model. G runs at the performer's own pace and its
output (with the input, which the foot fix follows) is time-warped after it. Why: a uniformly slowed walk keeps
its stride at a slower cadence, which G never trained on, and warping before G made old less old to the judges
(old: test walks, 3 seeds, 0.82 -> 0.87; train walks, 2 seeds, 0.87 / 0.82 -> 0.88 / 0.85; measured with 0.1.0).
Only the timing changes: the root's floor path is the same curve (sampled more densely) and the feet touch down
in the same order. A stream keeps its input's pace (it cannot wait for frames that have not come).

``arc_length_path_error`` and ``touchdown_order`` are the two checks that the warp kept the content.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from reslgan.data.features import HIPS, ROOT, planted_feet

#: ``--pace`` words: ``keep`` the input's timing, ``style`` the target style's pace; or a number (0.25..4).
PACE_WORDS = ("keep", "style")
PACE_RANGE = (0.25, 4.0)
#: Actions whose pace is measured: the walks and turns (runs have their own pace, and few styled runs exist); the
#: evaluation reports the same actions together (``action_group``).
WALK_ACTIONS = ("walk", "turn", "walk-left", "walk-right", "walk-back")
RUN_ACTIONS = ("run", "dash")


def action_group(action: str) -> str:
    """``walk+turn`` for walks and turns, ``run`` for runs and dashes, else ``other``: the kinds of motion the
    evaluation reports apart, and a style's posture is measured within."""
    if action in WALK_ACTIONS:
        return "walk+turn"
    if action in RUN_ACTIONS:
        return "run"
    return "other"


def style_paces(raw_windows: np.ndarray, styles: np.ndarray, actions: np.ndarray, neutral: str,
                targets: Sequence[str]) -> dict[str, float]:  # fmt: skip
    """Each target style's walking pace relative to neutral: its walks' mean forward speed over neutral's.

    ``raw_windows`` (N, W, 66) unnormalised features, ``styles`` and ``actions`` (N,) labels. A style with
    no walks gets 1.0 (its pace is unknown, so ``--pace style`` leaves it alone).
    """
    forward = np.asarray(raw_windows[..., ROOT][..., 1], np.float64).mean(1)  # (N,) m/s
    walks = np.isin(np.asarray(actions).astype(str), WALK_ACTIONS)
    styles = np.asarray(styles).astype(str)
    base = walks & (styles == neutral)
    if not base.any():
        return {s: 1.0 for s in targets}
    ref = float(forward[base].mean())
    return {s: (float(forward[walks & (styles == s)].mean()) / ref if (walks & (styles == s)).any() else 1.0)
            for s in targets}  # fmt: skip


def check_pace(pace: str | float) -> str | float:
    """``keep``, ``style``, or the playback speed as a float in ``PACE_RANGE``; ValueError for anything else."""
    if isinstance(pace, str) and pace in PACE_WORDS:
        return pace
    try:
        factor = float(pace)
    except (TypeError, ValueError):
        raise ValueError(f"--pace must be keep, style or a number in [{PACE_RANGE[0]:g}, {PACE_RANGE[1]:g}] "
                         f"(playback speed), got {pace!r}") from None  # fmt: skip
    if not (PACE_RANGE[0] <= factor <= PACE_RANGE[1]):
        raise ValueError(f"--pace {factor:g} is outside [{PACE_RANGE[0]:g}, {PACE_RANGE[1]:g}]")
    return factor


def pace_factor(pace: str | float, style: str, paces: Mapping[str, float]) -> float:
    """The time-warp factor of ``--pace`` for ``style``: 1 for ``keep``, the model's pace for ``style``, or the
    number itself (playback speed: 0.5 takes twice as long). ValueError for anything else."""
    pace = check_pace(pace)
    if isinstance(pace, str):
        return 1.0 if pace == "keep" else float(paces.get(style, 1.0))
    return pace


def warp(positions: np.ndarray, factor: float) -> np.ndarray:
    """Positions (T, J, 3) played back at ``factor`` times the speed, at the same frame rate (linear in time).

    The output has ``round((T - 1) / factor) + 1`` frames; frame k is the input at time ``k * factor`` frames,
    so the first and last frames are the input's and every pose in between is on the input's own trajectory.
    """
    p = np.asarray(positions, np.float64)
    if factor == 1.0:
        return p
    n = int(round((p.shape[0] - 1) / factor)) + 1
    t = np.minimum(np.arange(n) * factor, p.shape[0] - 1)
    lo = np.minimum(np.floor(t).astype(int), p.shape[0] - 2)
    w = (t - lo)[:, None, None]
    return (1.0 - w) * p[lo] + w * p[lo + 1]


def _resample_by_length(xz: np.ndarray, n: int) -> np.ndarray:
    seg = np.linalg.norm(np.diff(xz, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0:
        return np.repeat(xz[:1], n, axis=0)
    u = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(u, s, xz[:, 0]), np.interp(u, s, xz[:, 1])], axis=1)


def arc_length_path_error(reference: np.ndarray, output: np.ndarray, n: int = 200) -> float:
    """Mean distance (m) between the hips' floor paths of two clips (T, J, 3), each resampled to ``n`` points
    equally spaced along its own length: how far the output's path is from the input's as a curve, whatever the
    timing along it."""
    a = _resample_by_length(np.asarray(reference, np.float64)[:, HIPS][:, [0, 2]], n)
    b = _resample_by_length(np.asarray(output, np.float64)[:, HIPS][:, [0, 2]], n)
    return float(np.linalg.norm(a - b, axis=1).mean())


#: Touch-downs this close (s) to either end of the input are left out of ``order_kept``: whether a foot lands at
#: the first frame or was already down is where the clip was cut (and where the speed is a one-sided difference),
#: not a change of the step order. Steps take about 0.5 s, so 0.1 s never hides a whole step.
TOUCHDOWN_EDGE_S = 0.1


def touchdowns(contacts: np.ndarray, factor: float = 1.0) -> list[tuple[float, str]]:
    """The foot touch-downs of contacts (T, 4) (LeftFoot, LeftToeBase, RightFoot, RightToeBase) as
    ``(frame, "L" | "R")`` in time order: each frame a foot (ankle or toe) goes from no contact to contact.
    ``factor``: the clip was played at this speed (``warp``), so its frame k is frame ``k * factor`` of the
    unwarped clip, and the frames are given in the unwarped clip's time."""
    feet = planted_feet(contacts)
    down = feet[1:] & ~feet[:-1]
    return [((t + 1) * factor, "L" if j == 0 else "R") for t, j in zip(*np.nonzero(down), strict=True)]


def _merged(events: Sequence[tuple[float, str]]) -> str:
    feet = [foot for _, foot in events]
    return "".join(f for k, f in enumerate(feet) if k == 0 or f != feet[k - 1])


def touchdown_order(contacts: np.ndarray) -> str:
    """The sequence of foot touch-downs of contacts (T, 4), ``L``/``R`` in time order, repeats merged."""
    return _merged(touchdowns(contacts))


def order_kept(reference: np.ndarray, output: np.ndarray, factor: float, fps: float,
               edge_s: float = TOUCHDOWN_EDGE_S) -> bool:  # fmt: skip
    """Whether the output's feet touch down in the input's order: contacts (T, 4) of the input and (T', 4) of
    its stylisation played at ``factor`` times the speed.

    Compared over the same stretch of the walk: the input's touch-downs more than ``edge_s`` from either end,
    and the output's touch-downs from ``edge_s`` before the first of those to ``edge_s`` after the last.
    """
    edge, end = edge_s * fps, len(reference) - 1
    ref, out = touchdowns(reference), touchdowns(output, factor)
    inner = [e for e in ref if edge <= e[0] <= end - edge]
    if not inner:
        return _merged(ref) == _merged(out)
    seen = [e for e in out if inner[0][0] - edge <= e[0] <= inner[-1][0] + edge]
    return _merged(inner) == _merged(seen)
