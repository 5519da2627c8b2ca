"""A style's posture: its mean local-pose offset from neutral motion moving at the same speed.

Why: old and tired walks differ from neutral ones mostly by a large, sustained change of posture (trunk,
head, arms, knee bend), not by how the pose moves. A generator that starts near the identity and is held
back by the terms that keep its change small and slow (low-pass, change acceleration, small output init)
barely grows such a change from the adversarial signal alone. The offset measured here is that change,
read off the training data; the generator starts from it (``Generator.posture_prior``) and refines it, and
the evaluation's ``offset`` baseline applies it alone.

Two ways to measure it: ``speed`` pairs every neutral window with the ``k`` windows of the style whose root
moves most like it (the windows D compares G's output of that input with, ``gan.pairing: speed``), so the
offset is what the style looks like at the input's speed; ``plain`` is the difference of the two means.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from reslgan.data.features import N_POSE, ROOT
from reslgan.data.windows import window_starts
from reslgan.inference.pace import WALK_ACTIONS

#: How the offset is measured (the module docstring); ``none`` is no prior (a zero offset).
POSTURE_PRIORS = ("none", "speed", "plain")


def root_descriptors(windows: np.ndarray) -> np.ndarray:
    """Per window (N, 3) of unnormalised features (N, W, 66): mean forward speed (m/s), mean sideways speed (m/s,
    + to the left) and mean turning rate (rad/s, + to the left): how the root moves, what a speed pairing matches.

    Why signed: a walker leans into a curve and looks along it, so a left turn's pose differs from a right turn's
    at the same speed. Matched on the turning rate's size alone, a turn's own lean averaged out against turns the
    other way: ``--posture drop`` took it off as the performer's posture (a right turn then leaned left), and D
    accepted G's left turns for right ones.
    """
    root = np.asarray(windows[..., ROOT], dtype=np.float64)
    return np.stack([root[..., 1].mean(1), root[..., 2].mean(1), root[..., 0].mean(1)], axis=1)


def nearest_in_pool(queries: np.ndarray, pool: np.ndarray, k: int) -> np.ndarray:
    """(Q, min(k, P)) indices into ``pool`` of each query's nearest rows (descriptors scaled by the pool's spread)."""
    scale = np.maximum(pool.std(axis=0), 1e-3)
    d = (((queries[:, None, :] - pool[None, :, :]) / scale) ** 2).sum(-1)
    k = min(int(k), len(pool))
    return np.argsort(d, axis=1, kind="stable")[:, :k]


def posture_offsets(
    pose_means: np.ndarray, descriptors: np.ndarray, styles: np.ndarray, neutral: str, targets: Sequence[str],
    mode: str = "speed", k: int = 16,
) -> np.ndarray:  # fmt: skip
    """(len(targets), C) offset of each target style's mean pose from the neutral one's.

    ``pose_means`` (N, C): each window's mean pose (any units: normalised in, normalised out); ``descriptors``
    (N, D): each window's root motion (``root_descriptors``); ``styles`` (N,) labels. ``mode``: ``speed``,
    ``plain`` or ``none`` (zeros), see the module docstring.
    """
    if mode not in POSTURE_PRIORS:
        raise ValueError(f"unknown posture prior {mode!r}; choose one of {', '.join(POSTURE_PRIORS)}")
    pose_means = np.asarray(pose_means, dtype=np.float64)
    styles = np.asarray(styles)
    out = np.zeros((len(targets), pose_means.shape[1]))
    if mode == "none":
        return out
    neutral_idx = np.flatnonzero(styles == neutral)
    if len(neutral_idx) == 0:
        raise ValueError(f"no windows of the neutral style {neutral!r} to measure posture offsets from")
    for s, style in enumerate(targets):
        pool = np.flatnonzero(styles == style)
        if len(pool) == 0:
            raise ValueError(f"no windows of style {style!r} to measure its posture offset")
        if mode == "plain":
            out[s] = pose_means[pool].mean(0) - pose_means[neutral_idx].mean(0)
        else:
            near = pool[nearest_in_pool(descriptors[neutral_idx], descriptors[pool], k)]  # (Nn, k)
            out[s] = (pose_means[near].mean(1) - pose_means[neutral_idx]).mean(0)
    return out


def window_posture_offsets(
    windows: np.ndarray, styles: np.ndarray, neutral: str, targets: Sequence[str], mode: str = "speed",
    k: int = 16, raw: np.ndarray | None = None, actions: np.ndarray | None = None,
) -> np.ndarray:  # fmt: skip
    """``posture_offsets`` of windows (N, W, 66): (len(targets), 63) in the units of ``windows``.

    ``raw``: the same windows unnormalised, for the root descriptors (default: ``windows`` itself). ``actions``
    (N,): measure on the walks and turns only (``WALK_ACTIONS``), the kind of motion a style is judged and used on:
    a style's offset from neutral jumps, stretches or runs paired by root speed is the difference of the actions,
    not of the styles (it halved the old and tired offsets and turned them by 40-50 degrees on the shared data). A
    target style with no walk falls back to all of its windows.
    """
    windows = np.asarray(windows)
    descriptors = root_descriptors(windows if raw is None else raw)
    means = windows[..., :N_POSE].mean(1)
    styles = np.asarray(styles)
    if actions is None:
        return posture_offsets(means, descriptors, styles, neutral, targets, mode, k)
    walks = np.isin(np.asarray(actions).astype(str), WALK_ACTIONS)
    if not np.any(walks & (styles == neutral)):
        return posture_offsets(means, descriptors, styles, neutral, targets, mode, k)
    out = np.zeros((len(targets), means.shape[1]))
    for s, style in enumerate(targets):
        use = walks if np.any(walks & (styles == style)) else walks | (styles == style)
        out[s] = posture_offsets(means[use], descriptors[use], styles[use], neutral, [style], mode, k)[0]
    return out


def _offset_from_pool(means: np.ndarray, desc: np.ndarray, pool_means: np.ndarray, pool_desc: np.ndarray,
                      k: int) -> np.ndarray:  # fmt: skip
    """The mean over windows (``means`` (n, 63), ``desc`` (n, 3)) of each window's mean pose minus that of the ``k``
    pool windows whose root moves most alike: one posture offset (63,)."""
    near = nearest_in_pool(desc, pool_desc, min(k, len(pool_desc)))  # (n, k)
    return (means - pool_means[near].mean(1)).mean(0)


def performer_offsets(windows: np.ndarray, clips: np.ndarray, k: int = 16, raw: np.ndarray | None = None,
                      ) -> np.ndarray:  # fmt: skip
    """Each clip's own posture: the mean over its windows (N, W, 66) of the window's mean pose minus that of the
    ``k`` windows of other clips whose root moves most alike (C, 63), one row per clip in sorted order.

    Why: a performer stands and walks in their own way (the CMU walks of the shared data sit 5-7 cm per joint from
    the Bandai-2 walks at the same speed, these 1-2 cm); adding another clip's offset to a training input
    (``gan.input_posture_jitter``) shows G such postures, which the neutral train windows alone barely do.
    """
    windows, clips = np.asarray(windows), np.asarray(clips).astype(str)
    means = windows[..., :N_POSE].mean(1)
    desc = root_descriptors(windows if raw is None else raw)
    names = np.unique(clips)
    out = np.zeros((len(names), N_POSE))
    for c, name in enumerate(names):
        own, other = np.flatnonzero(clips == name), np.flatnonzero(clips != name)
        if len(other):
            out[c] = _offset_from_pool(means[own], desc[own], means[other], desc[other], k)
    return out


def offset_size(offset: np.ndarray) -> float:
    """The size of a pose offset (63,): the mean over the 21 joints of each joint's displacement (m)."""
    return float(np.linalg.norm(np.asarray(offset, dtype=np.float64).reshape(-1, 3), axis=1).mean())


#: ``reslgan stylize --posture``: ``drop`` the input performer's own posture before G, or ``keep`` it.
POSTURE_MODES = ("drop", "keep")
#: A clip's offset from the neutral reference beyond this (m per joint) is not one performer's way of standing but
#: another motion (a squat, a broken retarget): it is kept. The performers of the shared data sit 0.5-6.4 cm from
#: the others' neutral walks at the same speed; one CMU take at 22 cm is a different motion.
MAX_PERFORMER_OFFSET_M = 0.10
#: Neutral windows compared with each of a clip's windows (those whose root moves most alike): ``gan.pairing_k``.
REFERENCE_K = 16


def check_posture(mode: str) -> str:
    if mode not in POSTURE_MODES:
        raise ValueError(f"unknown posture mode {mode!r}; choose one of {', '.join(POSTURE_MODES)}")
    return mode


@dataclass(frozen=True)
class NeutralReference:
    """How neutral motion stands at each speed: the mean pose (N, 63) and root motion (N, 3) of N neutral training
    windows of ``window`` frames (a model file's add-style windows), in feature units."""

    means: np.ndarray
    descriptors: np.ndarray
    window: int

    @classmethod
    def of_windows(cls, raw_windows: np.ndarray) -> NeutralReference:
        """The reference of unnormalised neutral windows (N, W, 66)."""
        raw = np.asarray(raw_windows, dtype=np.float64)
        if raw.ndim != 3 or len(raw) == 0:
            raise ValueError(f"a neutral reference needs windows (N >= 1, W, 66), got {raw.shape}")
        return cls(raw[..., :N_POSE].mean(1), root_descriptors(raw), int(raw.shape[1]))


def clip_posture(features: np.ndarray, reference: NeutralReference, k: int = REFERENCE_K) -> np.ndarray:
    """A clip's own posture (63,), feature units: over its windows (the reference's length, half overlapping; the
    whole clip when shorter), each window's mean pose minus that of the ``k`` reference windows moving most alike,
    and never more than a quarter of the reference's windows.

    Why the quarter: with every window of a small reference a neighbour (a model trained on a few clips keeps ten),
    a right turn is compared with left turns and straight walks as much as with right turns, so its lean into the
    curve reads as its performer's posture and the drop takes it off (a real right turn leaned 0.2 degree out of
    its curve instead of 2.4 into it)."""
    k = min(int(k), max(1, len(reference.means) // 4))
    f = np.asarray(features, dtype=np.float64)
    w = reference.window
    starts = window_starts(len(f), w, max(1, w // 2), whole_if_short=True)
    wins = [f[a : a + w] for a in starts]
    means = np.stack([x[:, :N_POSE].mean(0) for x in wins])
    desc = np.concatenate([root_descriptors(x[None]) for x in wins])
    return _offset_from_pool(means, desc, reference.means, reference.descriptors, k)


def performer_posture(features: np.ndarray, reference: NeutralReference | None, mode: str) -> np.ndarray | None:
    """The posture offset (63,) ``--posture drop`` takes off a clip's pose channels before G, or None to keep the
    input's: mode ``keep``, no reference (a model file without neutral windows), or an offset larger than
    ``MAX_PERFORMER_OFFSET_M`` (another motion, not a posture).

    Why: a performer's own way of standing is part of their style, and the target style's posture should replace
    it. On the shared data the judges read real old or tired motion standing as a CMU performer stands as neutral
    (docs/results.md), and G adds its change to whatever posture comes in: dropping it lifted the share of train
    walks read as their target style from 0.87-0.90 to 0.93-0.95 over three seeds, the val walks (one performer)
    unchanged.
    """
    if check_posture(mode) == "keep" or reference is None:
        return None
    offset = clip_posture(features, reference)
    return offset if offset_size(offset) <= MAX_PERFORMER_OFFSET_M else None
