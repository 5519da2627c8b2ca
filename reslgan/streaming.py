"""Streaming stylization: push canonical frames one at a time, get stylised frames a fixed latency later.

The same computation as ``stylize.stylize_clip`` (without the foot fix), done incrementally:

1. features (``features.encode``): a frame's heading is its facing smoothed over ``facing_radius`` frames
   either side, and its velocities look one frame ahead, so feature t is known once frame
   t + facing_radius + 1 has arrived;
2. G: its LSTMs are causal, so their states carry over from frame to frame (``Generator.step``);
3. R: on windows of ``refine_window`` frames every ``refine_hop`` frames, blended with the same taper as
   offline (``models.refine_windowed`` with that window), so frame t is refined once the last window
   covering it is complete (at most ``refine_window - 1`` frames later);
4. the change from the input is low-passed (``smooth_sigma_frames``: ``lp_radius`` frames either side);
5. decode from the input's start, then IK onto the canonical skeleton, frame by frame.

``latency`` = facing_radius + refine_window + lp_radius frames is the most a frame waits (41 at 60 fps with
the default preset and a 16-frame refine window: 0.68 s; R runs once per hop, so some frames wait up to
``refine_hop - 1`` frames less). Offline and streaming agree (to float rounding) when the offline model runs
R with the streamer's window and hop, except on the last ``refine_window`` frames: offline adds one window
flush with the clip's end, which a stream cannot know in advance (``flush`` adds it when the stream ends).
The foot fix needs whole contact segments, so streams are not foot-fixed; the model's foot-contact loss is
what keeps their feet.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from scipy.ndimage import gaussian_filter1d

from reslgan import features as feat
from reslgan.kinematics import forward_kinematics, inverse_kinematics
from reslgan.models import TrainedModel, check_strength
from reslgan.models.refine import blend_weights, gaussian_kernel
from reslgan.skeleton import CANONICAL

_ACROSS = (feat._LEFT_UP_LEG, feat._RIGHT_UP_LEG, feat._LEFT_ARM, feat._RIGHT_ARM)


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


def _raw_facing(frame: np.ndarray) -> np.ndarray:
    """The unsmoothed unit facing direction of one frame (``features.facing_directions`` before the filter)."""
    la, ra, lh, rh = (frame[j] for j in _ACROSS)
    across = 0.5 * ((la - ra) + (lh - rh))
    facing = np.array([-across[2], 0.0, across[0]])
    norm = np.linalg.norm(facing)
    if norm < 1e-9:
        raise ValueError("raw facing direction undefined (hip and shoulder across-vectors vertical or cancelling)")
    return facing / norm


class Streamer:
    """Stylise a stream of canonical frames (21, 3) metres at the model's fps into ``style``.

    ``push(frame)`` returns the stylised frames that became final (usually one, none while the first
    ``latency`` frames fill the pipeline); ``flush()`` ends the stream and returns the rest.
    """

    def __init__(self, model: TrainedModel, style: str, *, refine_window: int = 16, refine_hop: int | None = None,
                 strength: float = 1.0):  # fmt: skip
        self.model = model
        self.strength = check_strength(strength)
        self.sid = torch.tensor([model.style_id(style)])
        self.fps = float(model.fps)
        self.window = int(refine_window)
        self.hop = int(refine_hop or max(1, self.window // 2))
        sigma = feat.FACING_SIGMA_S * self.fps
        self.facing_radius = int(4.0 * sigma + 0.5)  # scipy's gaussian_filter1d truncates at 4 sigma
        impulse = np.zeros(2 * self.facing_radius + 1)
        impulse[self.facing_radius] = 1.0
        self.facing_taps = gaussian_filter1d(impulse, sigma, mode="constant")
        self.smooth = float(model.smooth_sigma) if model.refine_mode != "full" else 0.0
        self.lp_taps = gaussian_kernel(self.smooth).numpy().astype(np.float64) if self.smooth > 0 else np.ones(1)
        self.lp_radius = len(self.lp_taps) // 2
        self.latency = self.facing_radius + (self.window if model.refine_mode != "none" else 1) + self.lp_radius
        self.blend = torch.as_tensor(blend_weights(self.window), dtype=torch.float32)[:, None]
        self._positions: list[np.ndarray] = []
        self._facing: list[np.ndarray] = []
        self._headings: dict[int, float] = {}  # smoothed headings of frames whose facing window is complete
        self._features: list[np.ndarray] = []  # raw features (66,) float64, final
        self._x: list[torch.Tensor] = []  # normalised input frames (66,)
        self._m: list[torch.Tensor] = []  # G's output frames (66,)
        self._acc = torch.zeros(0, 66)  # refined change (numerator) and blend weights, per frame
        self._norm = torch.zeros(0, 1)
        self._refined = 0  # frames whose refined change is final
        self._state: list | None = None
        self._next_window = 0
        self._emitted = 0
        self._heading_sum = 0.0
        self._xz = np.zeros(2)
        self._start: np.ndarray | None = None
        self._ended = False

    # ------------------------------------------------------------------------------------------------ stages

    def _heading(self, t: int, n: int) -> float:
        """Smoothed heading of frame t when frames [0, n) are known (nearest padding past either end)."""
        if t in self._headings:
            return self._headings[t]
        lo, hi = t - self.facing_radius, t + self.facing_radius + 1
        window = np.asarray(self._facing[max(lo, 0) : min(hi, n)])
        if lo < 0 or hi > n:
            window = np.concatenate([np.repeat(window[:1], max(0, -lo), 0), window,
                                     np.repeat(window[-1:], max(0, hi - n), 0)])  # fmt: skip
        f = self.facing_taps @ window
        heading = float(np.arctan2(f[0], f[2]))  # the direction's angle: normalising it first changes nothing
        if hi <= n or self._ended:
            self._headings[t] = heading
        return heading

    def _feature(self, t: int, n: int) -> np.ndarray:
        """Feature frame t (66,) when frames [0, n) are known and t + 1 < n (or t is the last frame)."""
        p = self._positions[t]
        h = self._heading(t, n)
        root = p[feat.HIPS] * [1.0, 0.0, 1.0]
        out = np.empty(feat.N_FEATURES)
        out[feat.POSITIONS] = feat.rotate_y(p - root, -h).reshape(-1)
        if t + 1 < n:
            nxt = self._positions[t + 1][feat.HIPS] * [1.0, 0.0, 1.0]
            out[feat.TURN] = feat.wrap_angle(self._heading(t + 1, n) - h) * self.fps
            step = feat.rotate_y(nxt - root, -h) * self.fps
            out[feat.FORWARD], out[feat.SIDEWAYS] = step[2], step[0]
        else:  # the last frame repeats the previous frame's velocities, as features.encode does
            out[feat.ROOT] = self._features[t - 1][feat.ROOT] if t else 0.0
        if t == 0:
            self._start = np.array([p[feat.HIPS, 0], p[feat.HIPS, 2], h])
        return out

    @torch.no_grad()
    def _advance_features(self, n: int, final: bool) -> None:
        """Compute every feature frame (and G's output for it) that frames [0, n) determine."""
        ready = n if final else max(0, n - self.facing_radius - 1)
        for t in range(len(self._features), ready):
            f = self._feature(t, n)
            self._features.append(f)
            x = torch.as_tensor(((f.astype(np.float32) - self.model.mean) / self.model.std)[None, None])
            m, self._state = self.model.generator.step(x, self.sid, self._state)
            self._x.append(x[0, 0])
            self._m.append(m[0, 0])

    @torch.no_grad()
    def _window(self, start: int, stop: int, blended: bool) -> None:
        """R over frames [start, stop) of M and of the input; accumulate the (blended) change."""
        m = torch.stack(self._m[start:stop])
        if len(self._acc) < stop:
            grow = stop - len(self._acc)
            self._acc = torch.cat([self._acc, torch.zeros(grow, 66)])
            self._norm = torch.cat([self._norm, torch.zeros(grow, 1)])
        if self.model.refine_mode == "full":
            y = self.model.refine(m[None])[0]
            change = y - torch.stack(self._x[start:stop])
        else:  # delta: R(M) - R(I) in one batch
            x = torch.stack(self._x[start:stop])
            y = self.model.refine(torch.stack([m, x]))
            change = y[0] - y[1]
        w = self.blend if blended else torch.ones(stop - start, 1)
        self._acc[start:stop] += w * change
        self._norm[start:stop] += w

    def _advance_refine(self, final: bool) -> None:
        n = len(self._m)
        if self.model.refine_mode == "none":
            self._refined = n
            return
        while self._next_window + self.window <= n:
            self._window(self._next_window, self._next_window + self.window, True)
            self._refined = self._next_window + self.hop
            self._next_window += self.hop
        if final:  # offline's last window, flush with the end (or the whole clip when it is short)
            if n <= self.window:
                self._window(0, n, False)
            elif (n - self.window) % self.hop:
                self._window(n - self.window, n, True)
            self._refined = n

    def _change(self, t: int) -> torch.Tensor:
        if self.model.refine_mode == "none":
            return self._m[t] - self._x[t]
        return self._acc[t] / self._norm[t]

    def _emit(self, final: bool) -> list[StreamFrame]:
        """The frames whose low-passed change is final, decoded and solved onto the canonical skeleton (one IK
        call for all of them: R finishes ``refine_hop`` frames at a time)."""
        n = len(self._m)
        last = n if final else self._refined - self.lp_radius
        ready = range(self._emitted, max(self._emitted, last))
        if not ready:
            return []
        world = np.stack([self._world(t, self._output(t)) for t in ready])
        quats, root = inverse_kinematics(world)
        self._emitted = ready.stop
        return [StreamFrame(t, quats[k], root[k]) for k, t in enumerate(ready)]

    def _output(self, t: int) -> np.ndarray:
        """Stylised feature frame t (66,), unnormalised: the input plus its low-passed change."""
        x = self._x[t]
        if self.model.refine_mode == "full":
            change = self._change(t)
        else:
            idx = np.clip(np.arange(t - self.lp_radius, t + self.lp_radius + 1), 0, self._refined - 1)
            taps = torch.as_tensor(self.lp_taps, dtype=torch.float32)
            change = taps @ torch.stack([self._change(int(i)) for i in idx])
        out = x + (change if self.strength == 1.0 else self.strength * change)
        y = out.numpy().astype(np.float64) * self.model.std + self.model.mean
        if self.model.generator.config.keep_root:
            y[feat.ROOT] = self._features[t][feat.ROOT]
        return y

    def _world(self, t: int, y: np.ndarray) -> np.ndarray:
        """``features.decode`` of frame t (21, 3) from the stream's start (frames are decoded in order)."""
        assert self._start is not None
        heading = self._start[2] + self._heading_sum / self.fps
        xz = self._start[:2] + self._xz
        world = feat.rotate_y(y[feat.POSITIONS].reshape(feat.N_JOINTS, 3), heading)
        world[:, 0] += xz[0]
        world[:, 2] += xz[1]
        step = feat.rotate_y(np.array([y[feat.SIDEWAYS], 0.0, y[feat.FORWARD]]), heading) / self.fps
        self._xz = self._xz + step[[0, 2]]
        self._heading_sum += y[feat.TURN]
        return world

    # ------------------------------------------------------------------------------------------------ API

    def push(self, frame: np.ndarray) -> list[StreamFrame]:
        """Add the next canonical frame (21, 3) metres; returns the stylised frames that became final."""
        if self._ended:
            raise ValueError("this stream has ended (flush was called); start a new Streamer")
        frame = np.asarray(frame, dtype=np.float64)
        if frame.shape != (feat.N_JOINTS, 3) or not np.isfinite(frame).all():
            raise ValueError(f"a frame must be finite canonical positions ({feat.N_JOINTS}, 3), got {frame.shape}")
        self._positions.append(frame)
        self._facing.append(_raw_facing(frame))
        self._advance_features(len(self._positions), final=False)
        self._advance_refine(final=False)
        return self._emit(final=False)

    def flush(self) -> list[StreamFrame]:
        """End the stream: the remaining frames, computed as offline computes a clip's last frames."""
        if self._ended:
            return []
        self._ended = True
        n = len(self._positions)
        if n < 2:
            raise ValueError(f"a stream needs at least 2 frames, got {n}")
        self._advance_features(n, final=True)
        self._advance_refine(final=True)
        return self._emit(final=True)

