"""Batches for training, drawn from the shards as pure functions of (seed, step).

All train windows are loaded once, normalised, and kept as one tensor on the training device (a
few thousand 120x66 windows are tens of MB), so a batch is one ``index_select`` and data waiting is
negligible; their foot contacts come along for the reconstruction loss's foot terms. The batch order
of a step depends only on the seed, the epoch and the step within it, never on RNG state carried
between steps: a resumed run sees exactly the batches the uninterrupted one would have.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from reslgan.data.shards import load_stats, load_windows
from reslgan.inference.posture import nearest_in_pool, root_descriptors

#: Independent random streams of one run (mixed into the seed so they never coincide).
_STREAM_REFINE, _STREAM_NEUTRAL, _STREAM_STYLE = 11, 12, 13


@dataclass
class WindowSet:
    """Normalised windows of one split and their style labels."""

    windows: torch.Tensor  # (N, W, 66) float32, normalised, on the training device
    styles: np.ndarray  # (N,) str
    mean: np.ndarray  # (66,) float32
    std: np.ndarray  # (66,) float32
    contacts: torch.Tensor | None = None  # (N, W, 4) float32 0/1 foot contacts, on the training device
    actions: np.ndarray | None = None  # (N,) str action labels
    clips: np.ndarray | None = None  # (N,) str clip names (which windows share a performer and a take)

    @property
    def n(self) -> int:
        return int(self.windows.shape[0])

    @property
    def window(self) -> int:
        return int(self.windows.shape[1])


def load_window_set(index_path: Path, stats_path: Path, split: str, device: torch.device,
                    exclude: Sequence[str] = ()) -> WindowSet:  # fmt: skip
    """Windows of ``split`` normalised with the stats file's mean/std, without those of the ``exclude`` styles
    (a style left out of training, to measure ``reslgan add-style`` against; the stats stay the shards')."""
    windows, columns = load_windows(Path(index_path), split=split)
    contacts, _ = load_windows(Path(index_path), split=split, dataset="contacts")
    mean, std = load_stats(Path(stats_path))
    if windows.shape[0] and windows.shape[-1] != mean.shape[0]:
        raise ValueError(f"{index_path}: windows have {windows.shape[-1]} features, {stats_path} has {mean.shape[0]}")
    styles = np.asarray(columns.get("style", np.zeros(len(windows))), dtype=str)
    actions = np.asarray(columns.get("action", np.full(len(windows), "")), dtype=str)
    clips = np.asarray(columns.get("clip", np.full(len(windows), "")), dtype=str)
    keep = ~np.isin(styles, list(exclude))
    windows, contacts, styles = windows[keep], contacts[keep], styles[keep]
    actions, clips = actions[keep], clips[keep]
    norm = (windows - mean) / std if windows.shape[0] else windows

    def as_tensor(a: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(np.ascontiguousarray(a, np.float32)).to(device)

    return WindowSet(as_tensor(norm), styles, mean, std, as_tensor(contacts), actions, clips)


def epoch_permutation(seed: int, epoch: int, n: int, stream: int) -> np.ndarray:
    """Order of ``n`` items in ``epoch``: a pure function of (seed, epoch, stream)."""
    return np.random.default_rng([seed, stream, epoch]).permutation(n)


class RefineBatches:
    """Minibatches over all train windows; one epoch = one pass in a fresh order."""

    def __init__(self, data: WindowSet, batch_size: int, seed: int) -> None:
        if data.n == 0:
            raise ValueError("no train windows to pretrain the refine net on")
        self.data, self.seed = data, seed
        self.batch_size = min(batch_size, data.n)
        self.steps_per_epoch = int(np.ceil(data.n / self.batch_size))
        self._epoch, self._perm = -1, np.zeros(0, np.int64)

    def batch(self, step: int) -> tuple[int, torch.Tensor]:
        """(epoch, windows (B, W, 66)) of 0-based ``step``."""
        epoch, k = divmod(step, self.steps_per_epoch)
        if epoch != self._epoch:
            self._epoch, self._perm = epoch, epoch_permutation(self.seed, epoch, self.data.n, _STREAM_REFINE)
        idx = self._perm[k * self.batch_size : (k + 1) * self.batch_size]
        return epoch, self.data.windows[torch.from_numpy(idx).to(self.data.windows.device)]


@dataclass
class GanBatch:
    epoch: int
    neutral: torch.Tensor  # (B, W, 66) input I
    style: torch.Tensor  # (B,) long target style ids
    real: list[torch.Tensor]  # d_steps x (B, W, 66): real windows of the matching styles, one set per D update
    contacts: torch.Tensor | None = None  # (B, W, 4) foot contacts of the inputs
    posture_shift: torch.Tensor | None = None  # (B, 63) another performer's posture offset added to G's input


#: How real windows are drawn for D: ``random`` (any window of the style, the paper) or ``speed`` (among the
#: ``pairing_k`` windows of the style whose root motion is closest to the input's, see ``window_descriptors``).
PAIRINGS = ("random", "speed")


def window_descriptors(data: WindowSet) -> np.ndarray:
    """``posture.root_descriptors`` of the set's windows (N, 3), unnormalised.

    What a neutral input's root does, so the real windows it is paired with move the same way: a D that
    compares a 1.1 m/s neutral walk's stylisation with 0.75 m/s old walks rewards G for slowing the legs
    down, which with the root kept is foot skating.
    """
    return root_descriptors(data.windows.cpu().numpy() * data.std + data.mean)


class GanBatches:
    """Neutral inputs in epoch order, a random target style for each, and real windows of that style.

    One epoch is one pass over the neutral train windows. Target styles are drawn uniformly per
    sample (not by window count) so rare styles get as many updates as common ones. Real windows are
    drawn as ``pairing`` says (``PAIRINGS``).
    """

    def __init__(
        self, data: WindowSet, neutral: str, target_styles: list[str], batch_size: int, d_steps: int, seed: int,
        pairing: str = "random", pairing_k: int = 16, performers: np.ndarray | None = None, jitter: float = 0.0,
    ) -> None:  # fmt: skip
        if pairing not in PAIRINGS:
            raise ValueError(f"gan.pairing must be one of {', '.join(PAIRINGS)}, got {pairing!r}")
        self.data, self.seed, self.d_steps = data, seed, d_steps
        # gan.input_posture_jitter: each input gets a random clip's posture offset (posture.performer_offsets) x jitter
        self.performers = None if performers is None or jitter == 0 else np.asarray(performers, np.float32) * jitter
        self.neutral_idx = np.flatnonzero(data.styles == neutral)
        if len(self.neutral_idx) == 0:
            raise ValueError(f"no train windows of the neutral style {neutral!r} (styles: {sorted(set(data.styles))})")
        self.pools = [np.flatnonzero(data.styles == s) for s in target_styles]
        self.batch_size = min(batch_size, len(self.neutral_idx))
        self.steps_per_epoch = int(np.ceil(len(self.neutral_idx) / self.batch_size))
        self._epoch, self._perm = -1, np.zeros(0, np.int64)
        # candidates[s][n]: the pool windows of style s that input window n may be paired with.
        self.candidates: list[np.ndarray] | None = None
        if pairing == "speed":
            desc = window_descriptors(data)
            row_of = np.full(data.n, -1)
            row_of[self.neutral_idx] = np.arange(len(self.neutral_idx))
            self._row_of = row_of
            self.candidates = [pool[nearest_in_pool(desc[self.neutral_idx], desc[pool], pairing_k)]
                               for pool in self.pools]  # fmt: skip

    def _take(self, idx: np.ndarray, tensor: torch.Tensor | None = None) -> torch.Tensor:
        tensor = self.data.windows if tensor is None else tensor
        return tensor[torch.from_numpy(idx).to(tensor.device)]

    def batch(self, step: int) -> GanBatch:
        epoch, k = divmod(step, self.steps_per_epoch)
        if epoch != self._epoch:
            perm = epoch_permutation(self.seed, epoch, len(self.neutral_idx), _STREAM_NEUTRAL)
            self._epoch, self._perm = epoch, self.neutral_idx[perm]
        idx = self._perm[k * self.batch_size : (k + 1) * self.batch_size]
        rng = np.random.default_rng([self.seed, _STREAM_STYLE, step])
        style = rng.integers(len(self.pools), size=len(idx))
        real = []
        for _ in range(self.d_steps):
            if self.candidates is None:
                picks = [self.pools[s][rng.integers(len(self.pools[s]))] for s in style]
            else:
                picks = [self.candidates[s][self._row_of[i]][rng.integers(self.candidates[s].shape[1])]
                         for s, i in zip(style, idx, strict=True)]  # fmt: skip
            real.append(self._take(np.array(picks, dtype=np.int64)))
        style_t = torch.from_numpy(style.astype(np.int64)).to(self.data.windows.device)
        contacts = None if self.data.contacts is None else self._take(idx, self.data.contacts)
        shift = None
        if self.performers is not None:  # drawn last, so the draws above are those of a run without it
            shift = torch.from_numpy(self.performers[rng.integers(len(self.performers), size=len(idx))])
            shift = shift.to(self.data.windows.device)
        return GanBatch(epoch, self._take(idx), style_t, real, contacts, shift)


def target_styles(styles: np.ndarray, neutral: str, min_windows: int) -> tuple[list[str], dict[str, int]]:
    """Non-neutral styles with at least ``min_windows`` train windows (sorted), and every style's count."""
    names, counts = np.unique(styles, return_counts=True)
    count = {str(n): int(c) for n, c in zip(names, counts, strict=True)}
    targets = sorted(s for s, c in count.items() if s != neutral and s and c >= min_windows)
    return targets, count
