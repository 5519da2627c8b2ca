"""A trained model loaded for inference: the model file's record and its G and R in numpy.

``TrainedModel.stylize_many`` is the offline network path, batched: every clip through G at once (padded at the
end; G is causal, so padding never reaches a clip's own frames), every R window of every clip as one batch
(R always sees whole ``refine_window``-frame windows, the length it was trained on, blended with a taper),
then ``output.combine`` and ``output.denormalise`` per clip. A batched clip and the same clip alone agree to
float rounding (sums of a different batch size), not bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from reslgan.data.filters import blend_weights
from reslgan.data.windows import window_starts
from reslgan.inference import nets, output
from reslgan.inference.model_file import ModelRecord, load_model_file, load_neutral_windows
from reslgan.inference.posture import NeutralReference

#: Clips padded into one G batch are grouped so the padding wastes at most this share of the frames.
_PAD_SLACK = 0.25


@dataclass
class TrainedModel:
    """A trained generator and refine net (numpy), ready to stylise unnormalised feature clips."""

    record: ModelRecord
    generator: nets.Generator
    refine: nets.Refine
    reference: NeutralReference | None = None  # how the training's neutral motion stands (``--posture drop``)

    @property
    def styles(self) -> list[str]:
        return self.record.styles

    @property
    def mean(self) -> np.ndarray:
        return self.record.mean

    @property
    def std(self) -> np.ndarray:
        return self.record.std

    @property
    def fps(self) -> float:
        return self.record.fps

    @property
    def variant(self) -> str:
        return self.record.variant

    @property
    def neutral(self) -> str:
        return self.record.neutral

    @property
    def config(self) -> dict:
        return self.record.config

    @property
    def paces(self) -> dict[str, float]:
        """Style -> walking pace relative to neutral, measured on the training walks (``reslgan.inference.pace``)."""
        return self.record.paces

    @property
    def keep_root(self) -> bool:
        return bool(self.record.generator_config.get("keep_root", False))

    # The refine settings are attributes a caller may change (bench/stream.py matches the streamer's window).
    @property
    def refine_mode(self) -> str:
        return self.record.refine_mode

    @property
    def smooth_sigma(self) -> float:
        return self.record.smooth_sigma_frames

    @property
    def refine_window(self) -> int:
        return self.record.refine_window

    @refine_window.setter
    def refine_window(self, value: int) -> None:
        self.record.refine_window = int(value)

    @property
    def refine_hop(self) -> int:
        return self.record.refine_hop

    @refine_hop.setter
    def refine_hop(self, value: int) -> None:
        self.record.refine_hop = int(value)

    def style_id(self, style: str) -> int:
        if style not in self.styles:
            raise ValueError(f"unknown style {style!r}; this model knows: {', '.join(self.styles)}")
        return self.styles.index(style)

    def style_weights(self, style: str) -> np.ndarray:
        """Weights (S,) over the model's styles of a style name, or of a mix ``"old:0.5,tired:0.5"`` (weights
        >= 0, scaled to sum to 1; ``"old:1"`` is ``"old"``). ValueError naming what is wrong."""
        out = np.zeros(len(self.styles), np.float32)
        if style in self.styles:
            out[self.styles.index(style)] = 1.0
            return out
        if ":" not in style:
            self.style_id(style)  # the unknown-style error, listing the styles
        for part in style.split(","):
            name, _, weight = part.partition(":")
            try:
                w = float(weight)
            except ValueError:
                raise ValueError(f"mix {style!r}: {part!r} is not STYLE:WEIGHT (e.g. old:0.5,tired:0.5)") from None
            if not (w >= 0.0 and np.isfinite(w)):
                raise ValueError(f"mix {style!r}: weights must be >= 0, got {w:g} for {name!r}")
            out[self.style_id(name.strip())] += w
        if out.sum() <= 0:
            raise ValueError(f"mix {style!r}: the weights sum to 0")
        return out / out.sum()

    def style_codes(self, styles: list[str]) -> np.ndarray:
        """What G takes for ``styles``: ids (N,), or weights (N, S) when one of them is a mix."""
        if all(s in self.styles for s in styles):
            return np.array([self.styles.index(s) for s in styles], dtype=np.int64)
        return np.stack([self.style_weights(s) for s in styles])

    def pace_of(self, style: str) -> float:
        """The walking pace of a style or a mix (the weighted paces) relative to neutral."""
        return float(sum(w * self.paces.get(name, 1.0) for name, w in zip(self.styles, self.style_weights(style),
                                                                          strict=True)))  # fmt: skip

    def normalise(self, features: np.ndarray) -> np.ndarray:
        return (np.asarray(features, dtype=np.float32) - self.mean) / self.std

    def stylize(self, features: np.ndarray, style: str, strength: float = 1.0) -> np.ndarray:
        """Stylised features (T, 66) float64 of unnormalised neutral features (T, 66)."""
        return self.stylize_many([features], [style], strength)[0]

    def stylize_many(self, clips: list[np.ndarray], styles: list[str], strength: float = 1.0) -> list[np.ndarray]:
        """``stylize`` of many clips (each (T_i, 66), with its own style) in a few batched network calls."""
        strength = output.check_strength(strength)
        if len(clips) != len(styles):
            raise ValueError(f"{len(clips)} clips but {len(styles)} styles")
        raw = [np.asarray(f, dtype=np.float64) for f in clips]
        for f in raw:
            if f.ndim != 2 or f.shape[1] != self.mean.shape[0] or f.shape[0] < 2:
                raise ValueError(f"features must be (T>=2, {self.mean.shape[0]}), got {f.shape}")
        ids = self.style_codes(styles)
        x = [self.normalise(f) for f in raw]
        m = self._generate(x, ids)
        need = output.refined_inputs(self.refine_mode)
        seqs = ([m[i] for i in range(len(x))] if "motion" in need else []) + (x if "neutral" in need else [])
        refined = self.refine_windowed(seqs)
        r_m = refined[: len(x)] if "motion" in need else [None] * len(x)
        r_i = refined[len(seqs) - len(x) :] if "neutral" in need else [None] * len(x)
        lowpass = output.lowpass_numpy(self.smooth_sigma)
        outs = []
        for k in range(len(x)):
            out = output.combine(self.refine_mode, m[k], x[k], r_m[k], r_i[k], lowpass, strength)
            outs.append(output.denormalise(out, raw[k], self.mean, self.std, self.keep_root))
        return outs

    def _generate(self, x: list[np.ndarray], ids: np.ndarray) -> list[np.ndarray]:
        """G over clips of any lengths: grouped by length, each group padded at the end into one batch."""
        order = sorted(range(len(x)), key=lambda i: len(x[i]))
        out: list[np.ndarray] = [np.empty(0)] * len(x)
        while order:
            longest = len(x[order[-1]])
            group = [i for i in order if len(x[i]) >= longest * (1 - _PAD_SLACK)]
            order = order[: len(order) - len(group)]
            batch = np.zeros((len(group), longest, x[group[0]].shape[1]), np.float32)
            for row, i in enumerate(group):
                batch[row, : len(x[i])] = x[i]
            y, _ = self.generator(batch, ids[group])
            for row, i in enumerate(group):
                out[i] = y[row, : len(x[i])]
        return out

    def refine_windowed(self, seqs: list[np.ndarray]) -> list[np.ndarray]:
        """R over each (T, 66) sequence as overlapping ``refine_window``-frame windows, blended with tapered
        weights (a sequence shorter than a window is its own window); all windows of one length in one batch."""
        window, hop = self.refine_window, self.refine_hop or max(1, self.refine_window // 2)
        pieces: dict[int, list[tuple[int, int]]] = {}  # window length -> (sequence, start)
        starts = []
        for k, s in enumerate(seqs):
            st = window_starts(len(s), window, hop, whole_if_short=True).tolist()
            starts.append(st)
            for a in st:
                pieces.setdefault(min(window, len(s)), []).append((k, a))
        results: dict[tuple[int, int], np.ndarray] = {}
        for length, items in pieces.items():
            y = self.refine(np.stack([seqs[k][a : a + length] for k, a in items]))
            results.update({item: y[n] for n, item in enumerate(items)})
        w = blend_weights(window).astype(np.float32)[:, None]
        outs = []
        for k, s in enumerate(seqs):
            if len(starts[k]) == 1:
                outs.append(results[(k, 0)])
                continue
            acc = np.zeros(s.shape, np.float32)
            norm = np.zeros((len(s), 1), np.float32)
            for a in starts[k]:
                acc[a : a + window] += w * results[(k, a)]
                norm[a : a + window] += w
            outs.append(acc / norm)
        return outs


def load_trained(path: str | Path) -> TrainedModel:
    """The GAN model file at ``path`` loaded for inference (no torch); ValueError naming the file if not one."""
    record, gen, ref = load_model_file(path)
    n_transfer = int(record.generator_config.get("transfer_layers", 2))
    keep_root = bool(record.generator_config.get("keep_root", False))
    neutral = load_neutral_windows(path)
    reference = None if neutral is None else NeutralReference.of_windows(neutral * record.std + record.mean)
    return TrainedModel(record, nets.Generator(gen, n_transfer, keep_root), nets.Refine(ref, record.refine_config),
                        reference)  # fmt: skip
