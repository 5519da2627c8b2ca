"""Streaming stylization: push canonical frames one at a time, get stylised frames a fixed latency later.

The same computation as ``stylize.stylize_clip`` with ``posture="keep"`` (without the foot fix: a stream cannot
know its clip's mean pose or whole contact segments in advance), done incrementally and for a crowd:
``CrowdStreamer`` streams N characters together (each its own style, all pushed on the same ticks), so their
networks run as one batch per tick and a crowd costs little more than one character; ``Streamer`` is one.

1. features: ``features.raw_facing`` per frame, smoothed over ``facing_radius`` frames either side
   (``features.facing_taps``), then ``features.pose_features`` / ``root_velocity`` (velocities look one frame
   ahead), so feature t is known once frame t + facing_radius + 1 has arrived;
2. G: its LSTMs are causal, so their states carry over from frame to frame (``inference.nets.Generator``);
3. R: on the windows offline runs (``windows.window_starts`` of ``refine_window`` frames every ``refine_hop``,
   the one schedule; the last one flush with the end when the stream ends), blended with the same taper
   (``TrainedModel.refine_windowed``), the change formed by ``output.change``; frame t is refined once the last
   window covering it is complete (at most ``refine_window - 1`` frames later);
4. the output stage (``inference.output``): the change low-passed with ``lowpass_taps`` (``lp_radius`` frames
   either side), ``apply_change`` (strength) and ``denormalise`` (keep root);
5. ``features.place`` / ``root_step`` from the input's start (decode), then one IK of the frames that became
   final (all characters in one call).

``latency`` = facing_radius + refine_window + lp_radius frames is the most a frame waits (41 at 60 fps with
the default preset and a 16-frame refine window: 0.68 s; R runs once per hop, so some frames wait up to
``refine_hop - 1`` frames less). Offline and streaming agree (to float rounding) when the offline model runs
R with the streamer's window and hop, except on the last ``refine_window`` frames: offline adds one window
flush with the clip's end, which a stream cannot know in advance (``flush`` adds it when the stream ends).
The foot fix needs whole contact segments, so streams are not foot-fixed; the model's foot-contact loss is
what keeps their feet. ``stream_on_own_rig`` puts streamed frames back on the input's own rig.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from reslgan.data import features as feat
from reslgan.data.filters import blend_weights
from reslgan.data.windows import window_starts
from reslgan.inference import output, shape
from reslgan.inference.engine import TrainedModel
from reslgan.inference.options import StylizeOptions
from reslgan.mocap.kinematics import forward_kinematics, inverse_kinematics
from reslgan.mocap.rotations import positive_w
from reslgan.mocap.skeleton import CANONICAL

if TYPE_CHECKING:
    from reslgan.mocap.motion import Motion
    from reslgan.mocap.retarget import Retargeted


@dataclass
class StreamFrame:
    """One stylised frame: its index in the stream and the local rotations (21, 4) and root position (3,) on
    the canonical skeleton that a BVH frame holds; ``positions`` (21, 3) is their FK, computed on first use."""

    index: int
    quats: np.ndarray
    root: np.ndarray
    _positions: np.ndarray | None = None

    @property
    def positions(self) -> np.ndarray:
        if self._positions is None:
            translations = CANONICAL.offsets.copy()[None]
            translations[:, 0] = self.root
            self._positions = forward_kinematics(CANONICAL, self.quats[None], translations)[0][0]
        return self._positions


class _Frames:
    """The recent frames of a growing (T, ...) array, indexed by absolute frame number (ints, slices or index
    arrays): ``forget(before)`` drops what no stage reads again, so a stream that runs for hours keeps a few
    hundred frames, and rows never written read as zeros (the refine accumulators rely on it)."""

    def __init__(self, shape: tuple[int, ...], dtype: type, capacity: int = 256) -> None:
        self.a = np.zeros((capacity, *shape), dtype)
        self.start = 0  # absolute frame of a[0]
        self.n = 0  # frames [0, n) exist; those before start are forgotten

    def grow(self, n: int) -> None:
        if n - self.start > len(self.a):
            bigger = np.zeros((max(n - self.start, 2 * len(self.a)), *self.a.shape[1:]), self.a.dtype)
            bigger[: len(self.a)] = self.a
            self.a = bigger
        self.n = max(self.n, n)

    def append(self, row: np.ndarray) -> None:
        self.grow(self.n + 1)
        self.a[self.n - 1 - self.start] = row

    def forget(self, before: int) -> None:
        """Drop frames before ``before`` once that frees half the buffer (one short copy every ~100 frames)."""
        drop = before - self.start
        if drop < len(self.a) // 2:
            return
        keep = max(0, self.n - before)  # (an accumulator may not have reached ``before`` yet)
        self.a[:keep] = self.a[drop : drop + keep].copy()
        self.a[keep:] = 0
        self.start, self.n = before, max(self.n, before)

    def _rel(self, idx: int | slice | np.ndarray) -> int | slice | np.ndarray:
        if isinstance(idx, slice):
            return slice(idx.start - self.start, idx.stop - self.start)
        return idx - self.start

    def __getitem__(self, idx: int | slice | np.ndarray) -> np.ndarray:
        return self.a[self._rel(idx)]

    def add(self, idx: slice, values: np.ndarray) -> None:
        self.a[self._rel(idx)] += values


class CrowdStreamer:
    """Stylise N characters' streams of canonical frames (N, 21, 3) metres at the model's fps, character k into
    ``styles[k]``. ``push(frames)`` returns, per character, the stylised frames that became final (usually one,
    none while the first ``latency`` frames fill the pipeline); ``flush()`` ends the streams and returns the rest.
    """

    def __init__(self, model: TrainedModel, styles: list[str], *, refine_window: int = 16,
                 refine_hop: int | None = None, strength: float = 1.0, posture_strength: float | None = None,
                 dynamics_strength: float | None = None, parts: str | None = None):  # fmt: skip
        self.model = model
        self.options = StylizeOptions(strength=strength, posture_strength=posture_strength,
                                      dynamics_strength=dynamics_strength, parts=parts)  # fmt: skip
        # shaped: G's whole change, then each frame split on the rotations against the running posture estimate
        self.strength = 1.0 if self.options.shaped else self.options.strength
        self._weights = self.options.joint_weights()
        self._held = np.zeros((len(styles), feat.N_JOINTS, 4))  # sums of the rotation changes so far (aligned)
        self._held_root = np.zeros((len(styles), 3))  # and of the root's change
        self.ids = model.style_codes(styles)
        self.n_chars = len(self.ids)
        self.fps = float(model.fps)
        self.mode = model.refine_mode
        self.window = int(refine_window)
        self.hop = int(refine_hop or max(1, self.window // 2))
        self.facing_taps = feat.facing_taps(self.fps)
        self.facing_radius = len(self.facing_taps) // 2
        self.lp_taps = output.lowpass_taps(model.smooth_sigma if self.mode != "full" else 0.0)
        self.lp_radius = len(self.lp_taps) // 2
        self.latency = self.facing_radius + (self.window if self.mode != "none" else 1) + self.lp_radius
        self.blend = blend_weights(self.window).astype(np.float32)[:, None, None]
        n = self.n_chars
        self._positions = _Frames((n, feat.N_JOINTS, 3), np.float64)
        self._facing = _Frames((n, 3), np.float64)
        self._headings: dict[int, np.ndarray] = {}  # smoothed headings (N,) of frames whose window is complete
        self._features = _Frames((n, feat.N_FEATURES), np.float64)  # raw features, final
        self._x = _Frames((n, feat.N_FEATURES), np.float32)  # normalised input
        self._m = _Frames((n, feat.N_FEATURES), np.float32)  # G's output
        self._acc = _Frames((n, feat.N_FEATURES), np.float32)  # refined change (numerator) and blend weights
        self._norm = _Frames((1, 1), np.float32)
        self._refined = 0  # frames whose refined change is final
        self._state = None
        self._next_window = 0
        self._emitted = 0
        self._heading_sum = np.zeros(n)
        self._xz = np.zeros((n, 2))
        self._start: np.ndarray | None = None
        self._ended = False

    # ------------------------------------------------------------------------------------------------ stages

    def _heading(self, t: int, n: int) -> np.ndarray:
        """Smoothed headings (N,) of frame t when frames [0, n) are known (nearest padding past either end)."""
        if t in self._headings:
            return self._headings[t]
        lo, hi = t - self.facing_radius, t + self.facing_radius + 1
        if lo >= 0 and hi <= n:  # the common case: a slice, no index array
            f = self.facing_taps @ self._facing[lo:hi].reshape(hi - lo, -1)
        else:
            f = self.facing_taps @ self._facing[np.clip(np.arange(lo, hi), 0, n - 1)].reshape(hi - lo, -1)
        f = f.reshape(self.n_chars, 3)
        heading = np.arctan2(f[:, 0], f[:, 2])  # the direction's angle: normalising it first changes nothing
        if t + self.facing_radius + 1 <= n or self._ended:
            self._headings[t] = heading
        return heading

    def _feature(self, t: int, n: int) -> np.ndarray:
        """Feature frames t (N, 66) when frames [0, n) are known and t + 1 < n (or t is the last frame)."""
        p = self._positions[t]
        h = self._heading(t, n)
        out = np.empty((self.n_chars, feat.N_FEATURES))
        out[:, feat.POSITIONS] = feat.pose_features(p, h)
        if t + 1 < n:
            out[:, feat.ROOT] = feat.root_velocity(p[:, feat.HIPS], self._positions[t + 1][:, feat.HIPS], h,
                                                   self._heading(t + 1, n), self.fps)  # fmt: skip
        else:  # the last frame repeats the previous frame's velocities, as features.encode does
            out[:, feat.ROOT] = self._features[t - 1][:, feat.ROOT] if t else 0.0
        if t == 0:
            self._start = np.stack([p[:, feat.HIPS, 0], p[:, feat.HIPS, 2], h], axis=-1)
        return out

    def _advance_features(self, n: int, final: bool) -> None:
        """Compute every feature frame (and G's output for it) that frames [0, n) determine."""
        ready = n if final else max(0, n - self.facing_radius - 1)
        for t in range(self._features.n, ready):
            f = self._feature(t, n)
            self._features.append(f)
            x = self.model.normalise(f)
            m, self._state = self.model.generator(x[:, None], self.ids, self._state)
            self._x.append(x)
            self._m.append(m[:, 0])

    def _window(self, start: int, stop: int, blended: bool) -> None:
        """R over frames [start, stop) of M and of the input, every character in one batch; accumulate the
        (blended) change."""
        m = self._m[start:stop].transpose(1, 0, 2)
        x = self._x[start:stop].transpose(1, 0, 2)
        if self.mode == "full":
            change = output.change("full", m, x, self.model.refine(m))
        else:  # delta: R on M and I in one batch
            y = self.model.refine(np.concatenate([m, x]))
            change = output.change("delta", m, x, y[: self.n_chars], y[self.n_chars :])
        w = self.blend if blended else np.ones((stop - start, 1, 1), np.float32)
        self._acc.grow(stop)
        self._norm.grow(stop)
        self._acc.add(slice(start, stop), w * change.transpose(1, 0, 2))
        self._norm.add(slice(start, stop), w)

    def _advance_refine(self, final: bool) -> None:
        n = self._m.n
        if self.mode == "none":
            self._refined = n
            return
        while self._next_window + self.window <= n:  # window_starts' regular windows, as their frames arrive
            self._window(self._next_window, self._next_window + self.window, True)
            self._refined = self._next_window + self.hop
            self._next_window += self.hop
        if final:  # the rest of offline's windows (window_starts): the one flush with the end, or the whole clip
            starts = window_starts(n, self.window, self.hop, whole_if_short=True)
            for a in starts[(starts >= self._next_window) | (starts % self.hop != 0)].tolist():
                self._window(a, min(a + self.window, n), len(starts) > 1)
            self._refined = n

    def _changes(self, idx: np.ndarray | slice) -> np.ndarray:
        if self.mode == "none":
            return output.change("none", self._m[idx], self._x[idx])
        return self._acc[idx] / self._norm[idx]

    def _emit(self, final: bool) -> list[list[StreamFrame]]:
        """The frames whose low-passed change is final, through the output stage, decoded and solved onto the
        canonical skeleton (one IK call for all characters and frames)."""
        n = self._m.n
        last = n if final else self._refined - self.lp_radius
        ready = range(self._emitted, max(self._emitted, last))
        if not ready:
            return [[] for _ in range(self.n_chars)]
        t = np.arange(ready.start, ready.stop)
        r = self.lp_radius
        if len(t) == 1 and t[0] >= r:  # a stream's usual tick: one frame, its window a slice
            change = (self.lp_taps @ self._changes(slice(t[0] - r, t[0] + r + 1)).reshape(2 * r + 1, -1))[None]
        else:
            window = np.clip(t[:, None] + np.arange(-r, r + 1), 0, self._refined - 1)
            change = np.einsum("k,rkcf->rcf", self.lp_taps, self._changes(window))
        change = change.reshape(len(t), self.n_chars, feat.N_FEATURES).astype(np.float32)
        out = output.apply_change(self._x[t], change, self.strength)
        y = output.denormalise(out, self._features[t], self.model.mean, self.model.std, self.model.keep_root)
        assert self._start is not None
        world = np.empty((len(t), self.n_chars, feat.N_JOINTS, 3))
        for k in range(len(t)):  # decode in order: the root integrates
            heading = self._start[:, 2] + self._heading_sum / self.fps
            xz = self._start[:, :2] + self._xz
            world[k] = feat.place(y[k], xz[:, 0], xz[:, 1], heading)
            self._xz += feat.root_step(y[k], heading, self.fps)
            self._heading_sum += y[k][:, feat.TURN]
        quats, root = inverse_kinematics(world.reshape(-1, feat.N_JOINTS, 3))
        quats = quats.reshape(len(t), self.n_chars, feat.N_JOINTS, 4)
        root = root.reshape(len(t), self.n_chars, 3)
        if self.options.shaped:
            quats, root = self._shaped(t, quats, root)
        self._emitted = ready.stop
        return [[StreamFrame(int(i), quats[k, c], root[k, c]) for k, i in enumerate(t)] for c in range(self.n_chars)]

    def _shaped(self, t: np.ndarray, quats: np.ndarray, root: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Frames ``t``' rotations (len(t), N, 21, 4) and roots (len(t), N, 3) shaped as offline shapes a clip
        (``inference.shape``), the posture being the running mean of the change over the frames so far (a
        stream cannot know its clip's mean): frame by frame, in order."""
        q_in, root_in = inverse_kinematics(self._positions[t].reshape(-1, feat.N_JOINTS, 3))
        q_in = q_in.reshape(quats.shape)
        root_in = root_in.reshape(root.shape)
        out_q, out_root = np.empty_like(quats), np.empty_like(root)
        for k, frame in enumerate(t):
            r = shape.rotation_change(q_in[k], quats[k])
            self._held += positive_w(r)
            self._held_root += root[k] - root_in[k]
            held = self._held / np.linalg.norm(self._held, axis=-1, keepdims=True)
            q, rt = shape.shaped_motion(q_in[k], root_in[k], quats[k], root[k], self.options.posture_share,
                                        self.options.dynamics_share, self._weights, held,
                                        self._held_root / (frame + 1))  # fmt: skip
            out_q[k], out_root[k] = q, rt
        return out_q, out_root

    def _forget(self) -> None:
        """Drop the frames no stage reads again: every read is at or after the first frame still to emit, less
        the low-pass, refine and facing windows (``_Frames.forget``; the headings of frames before it too)."""
        before = max(0, self._emitted - self.window - self.lp_radius - self.facing_radius - 2)
        for frames in (self._positions, self._facing, self._features, self._x, self._m, self._acc, self._norm):
            frames.forget(before)
        if len(self._headings) > 4 * (self.latency + self.window):
            self._headings = {t: h for t, h in self._headings.items() if t >= before}

    # ------------------------------------------------------------------------------------------------ API

    @property
    def frames_held(self) -> int:
        """Frames kept in memory (per character): bounded however long the stream runs."""
        return len(self._positions.a)

    def push(self, frames: np.ndarray) -> list[list[StreamFrame]]:
        """Add every character's next canonical frame (N, 21, 3) metres; returns, per character, the stylised
        frames that became final."""
        if self._ended:
            raise ValueError("this stream has ended (flush was called); start a new Streamer")
        frames = np.asarray(frames, dtype=np.float64)
        shape = (self.n_chars, feat.N_JOINTS, 3)
        if frames.shape != shape or not np.isfinite(frames).all():
            raise ValueError(f"a push must be finite canonical positions {shape}, got {frames.shape}")
        self._facing.append(feat.raw_facing(frames))
        self._positions.append(frames)
        self._advance_features(self._positions.n, final=False)
        self._advance_refine(final=False)
        out = self._emit(final=False)
        self._forget()
        return out

    def flush(self) -> list[list[StreamFrame]]:
        """End the streams: the remaining frames, computed as offline computes a clip's last frames."""
        if self._ended:
            return [[] for _ in range(self.n_chars)]
        self._ended = True
        n = self._positions.n
        if n < 2:
            raise ValueError(f"a stream needs at least 2 frames, got {n}")
        self._advance_features(n, final=True)
        self._advance_refine(final=True)
        return self._emit(final=True)


def stream_on_own_rig(target: Retargeted, frames: list[StreamFrame], fps: float) -> Motion:
    """Streamed frames (of ``target.positions`` pushed at the model's ``fps``) on the rig ``target`` was read
    from: a clip of those frames at the model's rate, each as the file path writes it on the own rig (a game loop
    takes its Euler angles and translations frame by frame; ``own_rig.frames_on_own_rig``)."""
    from reslgan.mocap.own_rig import frames_on_own_rig

    index = np.array([f.index for f in frames], dtype=np.int64)
    return frames_on_own_rig(target, index, np.stack([f.quats for f in frames]), np.stack([f.root for f in frames]),
                             fps)  # fmt: skip


class Streamer:
    """One character's stream (a ``CrowdStreamer`` of one): ``push(frame)`` with a (21, 3) frame."""

    def __init__(self, model: TrainedModel, style: str, *, refine_window: int = 16, refine_hop: int | None = None,
                 strength: float = 1.0, posture_strength: float | None = None,
                 dynamics_strength: float | None = None, parts: str | None = None):  # fmt: skip
        self.crowd = CrowdStreamer(model, [style], refine_window=refine_window, refine_hop=refine_hop,
                                   strength=strength, posture_strength=posture_strength,
                                   dynamics_strength=dynamics_strength, parts=parts)  # fmt: skip
        self.window, self.hop, self.latency = self.crowd.window, self.crowd.hop, self.crowd.latency

    @property
    def frames_held(self) -> int:
        """Frames kept in memory: bounded however long the stream runs."""
        return self.crowd.frames_held

    def push(self, frame: np.ndarray) -> list[StreamFrame]:
        """Add the next canonical frame (21, 3) metres; returns the stylised frames that became final."""
        frame = np.asarray(frame, dtype=np.float64)
        if frame.shape != (feat.N_JOINTS, 3):
            raise ValueError(f"a frame must be finite canonical positions ({feat.N_JOINTS}, 3), got {frame.shape}")
        return self.crowd.push(frame[None])[0]

    def flush(self) -> list[StreamFrame]:
        """End the stream: the remaining frames, computed as offline computes a clip's last frames."""
        return self.crowd.flush()[0]
