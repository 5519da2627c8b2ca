"""G and R as numpy matrix products: the same numbers as ``models.generator`` / ``models.refine`` in eval mode.

Why: a few tiny torch calls per frame cost more in overhead than their ~0.1 M multiply-adds, and torch cannot
be installed where users stylize (DCC tools, game engines). Weights are the torch state_dict's arrays (float32);
``tests/test_engine.py`` holds every output equal to the torch modules' to 1e-5.

Shapes are batch-first and channels-last throughout: (B, T, C). An LSTM's state is ``(h, c)`` per layer,
each (B, H); LSTMs are causal, so a batch of clips padded at the end gives each clip its own values.
"""

from __future__ import annotations

import numpy as np

from reslgan.data.features import HIPS_HORIZONTAL

State = list[tuple[np.ndarray, np.ndarray]]


class LSTM:
    """One torch ``nn.LSTM`` layer (gates i, f, g, o; ``b_ih + b_hh`` folded into one bias).

    sigmoid(z) = (tanh(z / 2) + 1) / 2, so the i, f, o columns of the weights and bias are stored halved
    (exact: a power of two) and one ``tanh`` over all four gates serves both nonlinearities: a stream runs
    this once per frame and layer, where the count of numpy calls is the cost.
    """

    def __init__(self, w: dict, prefix: str, layer: int = 0) -> None:
        w_ih = np.asarray(w[f"{prefix}weight_ih_l{layer}"], dtype=np.float32).T
        w_hh = np.asarray(w[f"{prefix}weight_hh_l{layer}"], dtype=np.float32).T
        b = (w[f"{prefix}bias_ih_l{layer}"] + w[f"{prefix}bias_hh_l{layer}"]).astype(np.float32)
        self.hidden = hd = w_hh.shape[0]
        scale = np.full(4 * hd, 0.5, np.float32)
        scale[2 * hd : 3 * hd] = 1.0  # the cell gate g keeps tanh(z)
        self.w_ih = np.ascontiguousarray(w_ih * scale)
        self.w_hh = np.ascontiguousarray(w_hh * scale)
        self.b = b * scale
        self.offset = (1.0 - scale).astype(np.float32)  # 0.5 on i, f, o; 0 on g
        self.scale = scale

    def zero_state(self, batch: int) -> tuple[np.ndarray, np.ndarray]:
        return np.zeros((batch, self.hidden), np.float32), np.zeros((batch, self.hidden), np.float32)

    def __call__(self, x: np.ndarray, state: tuple[np.ndarray, np.ndarray] | None = None,
                 ) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:  # fmt: skip
        """(B, T, I) -> outputs (B, T, H) and the state after the last frame."""
        b, t, _ = x.shape
        h, c = state if state is not None else self.zero_state(b)
        gates = (x.reshape(b * t, -1) @ self.w_ih + self.b).reshape(b, t, -1)  # every frame's input at once
        out = np.empty((b, t, self.hidden), np.float32)
        hd = self.hidden
        for k in range(t):
            a = np.tanh(gates[:, k] + h @ self.w_hh)
            a *= self.scale  # i, f, o: sigmoid = 0.5 tanh + 0.5; g: tanh
            a += self.offset
            c = a[:, hd : 2 * hd] * c + a[:, :hd] * a[:, 2 * hd : 3 * hd]
            h = a[:, 3 * hd :] * np.tanh(c)
            out[:, k] = h
        return out, (h, c)


def _leaky(x: np.ndarray) -> np.ndarray:
    return np.maximum(x, np.float32(0.2) * x)  # = where(x > 0, x, 0.2 x) for a slope below 1


class Linear:
    def __init__(self, w: dict, prefix: str) -> None:
        self.w = np.ascontiguousarray(w[f"{prefix}weight"].T, dtype=np.float32)
        self.b = np.asarray(w[f"{prefix}bias"], dtype=np.float32)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return (x.reshape(-1, x.shape[-1]) @ self.w + self.b).reshape(*x.shape[:-1], -1)  # 2-D: the fast product


class Generator:
    """``models.generator.Generator`` in numpy: encoder, residual transfer LSTMs with the style embedding,
    decoder, posture prior, and the input added back (only to the pose when G keeps the root)."""

    def __init__(self, w: dict, n_transfer: int, keep_root: bool = False) -> None:
        self.enc = (Linear(w, "enc_linear.0."), Linear(w, "enc_linear.2."))
        self.lstms = [LSTM(w, "enc_lstm.", 0), LSTM(w, "enc_lstm.", 1)]
        self.lstms += [LSTM(w, f"transfer.layers.{k}.") for k in range(n_transfer)]
        self.lstms.append(LSTM(w, "dec_lstm."))
        self.dec = (Linear(w, "dec_linear.0."), Linear(w, "dec_linear.2."))
        self.embedding = np.asarray(w["style_embedding.weight"], dtype=np.float32)
        self.prior = np.asarray(w["posture_prior"], dtype=np.float32)
        self.n_out = self.prior.shape[1]
        self.n_transfer = n_transfer
        # keep_root: the hips' horizontal offset from the root is the input's too (features.HIPS_HORIZONTAL)
        self.mask = np.ones(self.n_out, np.float32)
        if keep_root and self.n_out < 66:
            self.mask[list(HIPS_HORIZONTAL)] = 0.0

    def _rows(self, style: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The style embedding and posture-prior rows of ``style``: ids (B,), or weights (B, S) over the styles
        (a mix of styles through the model's own style code: the weighted rows)."""
        style = np.asarray(style)
        if style.ndim == 2:
            w = style.astype(np.float32)
            return w @ self.embedding, w @ self.prior
        return self.embedding[style], self.prior[style]

    def zero_state(self, batch: int) -> State:
        return [lstm.zero_state(batch) for lstm in self.lstms]

    def __call__(self, x: np.ndarray, style: np.ndarray, state: State | None = None) -> tuple[np.ndarray, State]:
        """``x`` (B, T, 66) normalised float32, ``style`` (B,) ids or (B, S) weights -> (B, T, 66) and the LSTM
        states after it.
        The whole clip, or the next frames of a stream given its ``state``: every layer is causal."""
        x = np.asarray(x, dtype=np.float32)
        state = state or [None] * len(self.lstms)
        new: State = []
        h = _leaky(self.enc[1](_leaky(self.enc[0](x))))
        embedding, prior = self._rows(style)
        for k, lstm in enumerate(self.lstms):
            if k == 2:  # the transfer stack's input carries the style
                h = h + embedding[:, None, :]
            y, s = lstm(h, state[k])
            new.append(s)
            h = h + y if 2 <= k < 2 + self.n_transfer else y
        delta = self.dec[1](_leaky(self.dec[0](h))) + prior[:, None, :]
        out = x.copy()
        out[..., : self.n_out] += delta if self.n_out == x.shape[-1] else delta * self.mask
        return out, new


class Refine:
    """``models.refine.RefineNet`` in eval mode: conv + ReLU + max-pool levels, then upsample + conv back;
    T edge-padded to a multiple of the pooling factor and cropped back (dropout is off at inference)."""

    def __init__(self, w: dict, config: dict) -> None:
        self.kernel, self.pool = int(config.get("kernel", 5)), int(config.get("pool", 2))
        self.upsample = str(config.get("upsample", "nearest"))
        n = len(config["channels"])
        self.enc = [self._conv(w, f"enc.{k}.") for k in range(n)]
        self.dec = [self._conv(w, f"dec.{k}.") for k in range(n)]
        self.factor = self.pool**n

    def _conv(self, w: dict, prefix: str) -> tuple[np.ndarray, np.ndarray]:
        weight = np.asarray(w[f"{prefix}weight"], dtype=np.float32)  # (out, in, k)
        return np.ascontiguousarray(weight.transpose(2, 1, 0).reshape(-1, weight.shape[0])), w[f"{prefix}bias"]

    def _apply(self, h: np.ndarray, conv: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
        """Conv1d ('same' zero padding) of (B, T, C) as one product over the stacked shifted frames."""
        b, t, c = h.shape
        pad = self.kernel // 2
        hp = np.zeros((b, t + 2 * pad, c), np.float32)
        hp[:, pad : pad + t] = h
        cols = np.concatenate([hp[:, j : j + t] for j in range(self.kernel)], axis=-1)
        return cols @ conv[0] + conv[1]

    def _up(self, h: np.ndarray) -> np.ndarray:
        p, n = self.pool, h.shape[1]
        if self.upsample == "nearest":
            return np.repeat(h, p, axis=1)
        src = np.maximum((np.arange(n * p) + 0.5) / p - 0.5, 0.0)  # torch's linear, align_corners=False
        i0 = np.minimum(np.floor(src).astype(np.int64), n - 1)
        i1 = np.minimum(i0 + 1, n - 1)
        lam = (src - i0).astype(np.float32)[None, :, None]
        return (1 - lam) * h[:, i0] + lam * h[:, i1]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """(B, T, 66) normalised -> (B, T, 66)."""
        x = np.asarray(x, dtype=np.float32)
        t = x.shape[1]
        extra = (-t) % self.factor
        h = np.concatenate([x, np.repeat(x[:, -1:], extra, axis=1)], axis=1) if extra else x
        for conv in self.enc:
            h = np.maximum(self._apply(h, conv), 0.0)
            b, n, c = h.shape
            h = h.reshape(b, n // self.pool, self.pool, c).max(axis=2)
        for k, conv in enumerate(self.dec):
            h = self._apply(self._up(h), conv)
            if k < len(self.dec) - 1:
                h = np.maximum(h, 0.0)
        return h[:, :t]

