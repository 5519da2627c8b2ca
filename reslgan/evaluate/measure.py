"""Measuring one output: every metric of one stylised clip, as one row of ``metrics.parquet``.

An output is measured as the user gets it from ``reslgan stylize``: the final positions on the canonical
skeleton (after IK and, by default, the foot fix), re-encoded to features for the judges, the spectra
and the Gram distance. Content errors compare it with its input clip; skating and jitter are measured
by the same rules on outputs, inputs and real clips.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from reslgan.data import features as feat
from reslgan.data.clips import Clip
from reslgan.evaluate import metrics, turns
from reslgan.evaluate.actions import ACTION_CLASSES, TURNABLE_ACTIONS, window_actions
from reslgan.evaluate.baselines import GramStyle
from reslgan.evaluate.judges import Judges
from reslgan.inference.pace import action_group
from reslgan.inference.stylize import StylizedClip


def action_column(action: str, what: str) -> str:
    """The row column counting an output's windows of ``action`` (``what``: ``n``) or those read as it (``ok``)."""
    return f"action_{what}_{action.replace('-', '_')}"


#: Per action class: how many of an output's windows show it, and how many of those the action judge reads so.
ACTION_COUNT_COLUMNS = tuple(action_column(a, w) for a in ACTION_CLASSES for w in ("n", "ok"))
CONTENT_COLUMNS = ("traj_err_m", "traj_end_err_m", "turn_vel_err", "fwd_vel_err", "side_vel_err", "joint_vel_err")
ROW_COLUMNS = (
    "method", "style", "clip", "action", "group", "frames", *CONTENT_COLUMNS, "jitter", "jitter_input",
    "jitter_ratio", "skating_ratio", "skating_before_fix", "skating_input", "contacts_kept", "slide_speed_mps",
    "raw_bone_err_max", "raw_bone_err_mean", "export_bone_err_max", "export_dev_max_m", "pred_style", "style_correct",
    "pred_style_pose", "style_pose_correct", "pred_action", "action_correct", *ACTION_COUNT_COLUMNS,
    "lean_in_deg", "lean_out_deg", "lean_off_deg", "heading_err_deg", "posture_share", "posture_cos",
    "posture_top_m", "posture_top_real_m", "dynamics_share", "dynamics_cos",
    "gram_dist", "spectral_dist", "ms", "fps", "error",
)  # fmt: skip
TEXT_COLUMNS = ("method", "style", "clip", "action", "group", "pred_style", "pred_style_pose", "pred_action", "error")


@dataclass
class Output:
    """The positions (T, 21, 3) of one output at each stage: what the file holds, before the foot fix, raw."""

    final: np.ndarray
    before_fix: np.ndarray
    raw: np.ndarray
    dropped: np.ndarray | None = None  # (63,) the input performer's posture the output was made without (m)

    @classmethod
    def of(cls, result: StylizedClip) -> Output:
        """The stages of an exported stylization (``stylize.StylizedClip``)."""
        return cls(result.final, result.projected, result.raw, result.dropped_posture)


@dataclass
class StyleReference:
    """What an output of one target style is compared with: real train windows of that style."""

    exemplars: np.ndarray  # (N, W, 66) real train windows (subsampled to max_exemplars)
    spectrum: np.ndarray  # (bins, key joints) mean key-joint spectrum of the exemplars
    key_joints: tuple[int, ...]
    gram: GramStyle
    fmd_features: dict[str, np.ndarray]  # action group -> style-judge embeddings of real train windows


def style_references(
    styles: Sequence[str], train: tuple[np.ndarray, dict[str, np.ndarray]], judges: Judges, refine,
    fps: float, ecfg: Mapping, rng: np.random.Generator,
) -> tuple[dict[str, StyleReference], list[str]]:  # fmt: skip
    """Exemplars, mean spectra, Gram targets and FMD reference features of each style (none without train windows).

    ``refine`` is the pretrained ``TrainedRefine`` whose encoder the Gram distance uses.
    """
    windows, cols = train
    groups = np.array([action_group(a) for a in cols["action"]])
    refs, notes = {}, []
    for style in styles:
        where = np.flatnonzero(cols["style"] == style)
        if len(where) == 0:
            notes.append(f"style {style!r} has no real train windows: its spectral and Gram distances and FMD are n/a")
            continue
        joints = metrics.key_joints(style, ecfg["key_joints"] or None)
        ex = windows[where[_subsample(len(where), int(ecfg["max_exemplars"]), rng)]].astype(np.float64)
        spectrum = metrics.mean_spectrum(list(ex), fps, joints, float(ecfg["spectrum_max_hz"]),
                                         int(ecfg["spectrum_bins"]))  # fmt: skip
        fmd: dict[str, np.ndarray] = {}
        for group in ("all", *sorted(set(groups[where].tolist()))):
            pool = where if group == "all" else where[groups[where] == group]
            fmd[group] = judges.style.embed(windows[pool[_subsample(len(pool), int(ecfg["fmd_max_windows"]), rng)]])
        refs[style] = StyleReference(ex, spectrum, joints, GramStyle(refine.refine, refine.mean, refine.std, list(ex)),
                                     fmd)  # fmt: skip
    return refs, notes


def posture_figures(change: np.ndarray, real: np.ndarray) -> dict[str, float]:
    """How much of a style's posture an output carries: its mean posture change from its input ``change`` (63,)
    against the real style's mean change from neutral ``real`` (63,), both facing-frame local joint positions (m).
    ``posture_share``: the change projected on the real one (1.0: all of it); ``posture_cos``: their direction;
    ``posture_top_m`` / ``posture_top_real_m``: the move (m) of the joint the real style moves most, output and
    real."""
    share, cos = metrics.share_and_cosine(change, real)
    if not np.isfinite(share):
        return {}
    real = np.asarray(real, np.float64).reshape(-1, 3)
    top = int(np.argmax(np.linalg.norm(real, axis=1)))
    return {"posture_share": share, "posture_cos": cos,
            "posture_top_m": float(np.linalg.norm(np.asarray(change, np.float64).reshape(-1, 3)[top])),
            "posture_top_real_m": float(np.linalg.norm(real[top]))}  # fmt: skip


def dynamics_figures(spread_change: np.ndarray, real: np.ndarray) -> dict[str, float]:
    """How much of a style's dynamics an output carries: the change of each pose channel's spread over time (its
    standard deviation, output minus input) ``spread_change`` (63,) against the real style's (the style's walks
    minus the neutral ones, per window) ``real`` (63,), m. ``dynamics_share``: projected (1.0: all of it);
    ``dynamics_cos``: their direction. Why the spread: the dynamics of a style is how much each joint moves about
    its mean pose (a wider arm swing, a stiffer trunk), which a mean change cannot show."""
    share, cos = metrics.share_and_cosine(spread_change, real)
    return {"dynamics_share": share, "dynamics_cos": cos} if np.isfinite(share) else {}


def _subsample(n: int, k: int, rng: np.random.Generator) -> np.ndarray:
    return np.arange(n) if n <= k else np.sort(rng.choice(n, k, replace=False))


class Measurer:
    """Computes one metrics row per output and collects what FMD and the spectra figures need."""

    def __init__(self, judges: Judges, refs: Mapping[str, StyleReference], fps: float, ecfg: Mapping,
                 postures: Mapping[str, np.ndarray] | None = None,
                 spreads: Mapping[str, np.ndarray] | None = None) -> None:  # fmt: skip
        self.judges, self.refs, self.fps = judges, refs, fps
        self.postures = dict(postures or {})  # style -> the real style's mean posture change (63,) m
        self.spreads = dict(spreads or {})  # style -> the real style's change of each channel's spread (63,) m
        self.window_s = float(ecfg["traj_window_s"])
        self.skating = (float(ecfg["skating_height_m"]), float(ecfg["skating_speed_mps"]))
        self.spectrum_args = (float(ecfg["spectrum_max_hz"]), int(ecfg["spectrum_bins"]))
        self.embeddings: dict[tuple[str, str, str], list[np.ndarray]] = {}
        self.spectra: dict[tuple[str, str], list[np.ndarray]] = {}
        self._input_cache: dict[str, tuple[float, float]] = {}
        self.posture_changes: dict[tuple[str, str], list[np.ndarray]] = {}  # walks and turns' mean pose changes
        self.input_poses: dict[str, np.ndarray] = {}  # their inputs' mean poses (63,), by clip

    def _skate(self, positions: np.ndarray) -> tuple[float, float]:
        return metrics.skating(positions, self.fps, *self.skating)

    def _input_figures(self, clip: Clip) -> tuple[float, float]:
        """(jitter, skating) of an input clip, once per clip."""
        if clip.name not in self._input_cache:
            p = np.asarray(clip.positions, np.float64)
            self._input_cache[clip.name] = (metrics.jitter(p, self.fps), self._skate(p)[0])
        return self._input_cache[clip.name]

    def __call__(self, method: str, style: str, clip: Clip, out: Output | None, content: bool = True) -> dict:
        """The row of ``out`` (an output of ``clip`` in ``style``; None: the clip itself, for real clips)."""
        group = action_group(clip.action)
        row: dict = {c: math.nan for c in ROW_COLUMNS}
        row.update(method=method, style=style, clip=clip.name, action=clip.action, group=group,
                   frames=int(clip.n_frames), error="", pred_style="", pred_style_pose="", pred_action="")  # fmt: skip
        if out is None:
            p = np.asarray(clip.positions, np.float64)
            out = Output(p, p, p)
        if not all(np.isfinite(x).all() for x in (out.final, out.raw)):
            row["error"] = "non-finite output"
            return row
        features = feat.encode(out.final, self.fps)
        if content:
            row.update(metrics.content_errors(clip.positions, out.final, self.fps, self.window_s))
            row["jitter_input"], row["skating_input"] = self._input_figures(clip)
            row["contacts_kept"] = metrics.contacts_kept(clip.positions, out.final, self.fps)
        row["jitter"] = metrics.jitter(out.final, self.fps)
        row["jitter_ratio"] = row["jitter"] / row["jitter_input"] if content else math.nan
        row["raw_bone_err_max"], row["raw_bone_err_mean"] = metrics.bone_length_error(out.raw)
        row["export_bone_err_max"] = metrics.bone_length_error(out.final)[0]
        row["export_dev_max_m"] = float(np.abs(out.before_fix - out.raw).max())
        row["skating_ratio"], row["slide_speed_mps"] = self._skate(out.final)
        row["skating_before_fix"] = self._skate(out.before_fix)[0]
        for name, judge, correct in (("pred_style", self.judges.style, style),
                                     ("pred_style_pose", self.judges.style_pose, style)):  # fmt: skip
            row[name] = judge.predict_clip(features)[0]
            row[name.replace("pred_", "") + "_correct"] = float(row[name] == correct)
        row.update(self._actions(clip, features))
        if content and style in self.postures:
            # from the posture the style was put on: the input's (the data stage's encode) less its performer's own,
            # which --posture drop takes off first (a CMU performer's 5-6 cm per joint are no part of any style)
            before = np.asarray(clip.features, np.float64)[:, : feat.N_POSE].mean(axis=0)
            if out.dropped is not None:
                before = before - out.dropped
            change = features[:, : feat.N_POSE].mean(axis=0) - before
            row.update(posture_figures(change, self.postures[style]))
            if style in self.spreads:
                spread = features[:, : feat.N_POSE].std(axis=0) - np.asarray(clip.features)[:, : feat.N_POSE].std(0)
                row.update(dynamics_figures(spread, self.spreads[style]))
            if group == "walk+turn":  # the report's mean-pose figure
                self.posture_changes.setdefault((method, style), []).append(change)
                self.input_poses[clip.name] = before
        if content and len(out.final) == clip.n_frames:
            row.update(turns.turn_figures(clip.positions, out.final, self.fps))
            if clip.action not in TURNABLE_ACTIONS:  # a run's few curving frames lean by noise: lean is a walk's
                row["lean_in_deg"] = row["lean_out_deg"] = math.nan
            row["lean_off_deg"] = abs(row["lean_out_deg"] - row["lean_in_deg"])
        ref = self.refs.get(style)
        if ref is not None:
            spec = metrics.joint_spectrum(features, self.fps, ref.key_joints, *self.spectrum_args)
            row["spectral_dist"] = metrics.spectral_distance(spec, ref.spectrum)
            row["gram_dist"] = ref.gram.distance(features)
            self.spectra.setdefault((method, style), []).append(spec)
        windows = self.judges.style.embed(self.judges.style.clip_windows(features))
        for g in ("all", group):
            self.embeddings.setdefault((method, style, g), []).append(windows)
        return row

    def _actions(self, clip: Clip, features: np.ndarray) -> dict:
        """CRA of one output, window by window: each window of the output is read by the action judge and compared
        with what the input's window at the same frames shows (``actions.window_actions``; the output's own root
        when a pace change gave it another length). ``action_correct``: the share of its scored windows read right;
        ``pred_action``: the action read most often; per action class the window counts (``ACTION_COUNT_COLUMNS``)."""
        judge = self.judges.action
        windows = judge.clip_windows(features)
        own = clip.features if len(clip.features) == len(features) else features
        labels = window_actions([clip.action] * len(windows), judge.clip_windows(own), self.fps)
        pred = judge.predict(windows).astype(str)
        scored = labels != ""
        out: dict = {}
        for a in ACTION_CLASSES:
            out[action_column(a, "n")] = float(np.sum(labels == a))
            out[action_column(a, "ok")] = float(np.sum((labels == a) & (pred == a)))
        values, counts = np.unique(pred, return_counts=True)
        out["pred_action"] = str(values[counts.argmax()]) if len(values) else ""
        out["action_correct"] = float(np.mean(pred[scored] == labels[scored])) if scored.any() else math.nan
        return out

    def fmd(self) -> dict[tuple[str, str, str], float]:
        """Fréchet distance per (method, style, group) between output and real train windows' embeddings."""
        out = {}
        for (method, style, group), chunks in self.embeddings.items():
            ref = self.refs.get(style)
            if ref is not None and group in ref.fmd_features:
                out[(method, style, group)] = metrics.frechet_distance(np.concatenate(chunks), ref.fmd_features[group])
        return out
