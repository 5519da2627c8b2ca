"""Stylization: a trained Res-LGAN model applied to a whole clip, from BVH in to BVH out.

The path is the data stage's path run forwards and then backwards: read any supported BVH, drop a
CMU T-pose frame, retarget onto the canonical skeleton at the model's frame rate, encode, G (+ R)
on the features (``reslgan.inference``: numpy, no torch), decode from the input's own start position and
heading, project onto the canonical skeleton once (IK), pin the feet where the input had them planted (on by
default; the legs' rotations of that IK are re-solved, ``kinematics.refit_chain``) and write BVH: on the
input's own rig by default (``reslgan.mocap.own_rig``: its joints, OFFSETs, CHANNELS and frame time), or on the
canonical skeleton (``rig="canonical"``).
``stylize_clips`` is that path for canonical positions (many clips through the networks together), and the
evaluation calls it too, so its numbers are those of exactly the motion a user gets in the file;
``finish_clip`` is its second half (decoded positions -> exported motion), which the Gram baseline shares.
``stylize_files`` = read -> ``stylize_clips`` -> ``output_motion`` -> BVH for many files, ``stylize_file`` for one,
``reslgan.inference.batch`` over folders; one frame at a time: ``Streamer`` (``reslgan.inference.streaming``).

The network's raw output does not have exactly canonical bone lengths (the reconstruction loss only
pulls it there); IK fixes them by keeping each bone's direction. The report states the raw error (the
exported clip's is ~1e-15 m by construction: ``tests/test_stylize.py`` checks it).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from reslgan.inference import shape
from reslgan.inference.bundled import resolve_model
from reslgan.inference.engine import TrainedModel
from reslgan.inference.options import DEFAULT, StylizeOptions
from reslgan.inference.pace import pace_factor, warp
from reslgan.inference.posture import offset_size, performer_posture
from reslgan.mocap.skeleton import CANONICAL

if TYPE_CHECKING:
    from reslgan.mocap.motion import Motion
    from reslgan.mocap.retarget import Retargeted


@dataclass
class StylizeReport:
    """What ``stylize_file`` did, with the quality figures a user should see."""

    input: str
    output: str
    style: str
    family: str
    rig: str  # what the file is written on: "own" (the input's skeleton) or "canonical"
    joints: int
    frames: int
    fps: float
    seconds: float
    raw_bone_error_m: float  # max |bone length - canonical| of the decoded network output, before IK
    skating_input: float  # skating ratio of the (retargeted) input
    skating_before: float  # skating ratio of the stylised motion before the foot fix
    skating_after: float | None = None  # after the foot fix (None when it was turned off)
    contacts_kept: float = float("nan")  # share of the input's planted-foot frames where the output's is planted
    posture_m: float | None = None  # size of the input's own posture dropped before G (m per joint); None: kept
    dropped_tpose: bool = False
    previews: list[str] = field(default_factory=list)

    def summary(self) -> str:
        """A few lines for the command line."""
        lines = [
            f"{self.output}: {self.frames} frames at {self.fps:g} fps, style {self.style!r} "
            f"(input {self.input}, skeleton {self.family}{', T-pose frame 0 dropped' if self.dropped_tpose else ''})",
            f"  written on {'the input' + chr(39) + 's own rig' if self.rig == 'own' else 'the canonical skeleton'} "
            f"({self.joints} joints{'; --rig canonical: the canonical 21' if self.rig == 'own' else ''})",
            f"  took {self.seconds:.2f} s; bone-length error of the network's output "
            f"{self.raw_bone_error_m * 1000:.2f} mm (exported: the skeleton's bones exactly)",
            f"  foot skating ratio: input {self.skating_input:.3f}, output {self.skating_before:.3f}"
            + (f", after the foot fix {self.skating_after:.3f}" if self.skating_after is not None else
               " (foot fix off)"),
            f"  feet planted where the input's are: {self.contacts_kept:.1%} of its planted frames",
            "  the input's own posture: " + (f"dropped ({self.posture_m * 100:.1f} cm per joint off the model's "
                                             "neutral motion at its speed; --posture keep keeps it)"
                                             if self.posture_m is not None else "kept"),
        ]  # fmt: skip
        lines += [f"  preview: {p}" for p in self.previews]
        return "\n".join(lines)


@dataclass(eq=False)
class StylizedClip:
    """Every stage of one stylised clip, positions (T, 21, 3) metres: what evaluation and the report need.

    ``final`` (what the BVH holds) is FK of ``quats``/``root``, computed on first use: writing the BVH
    needs only the rotations.
    """

    input: np.ndarray  # retargeted input positions
    raw: np.ndarray  # decoded network output (root integrated from the input's start)
    quats: np.ndarray  # (T, 21, 4) local rotations of the final motion on CANONICAL (from the IK)
    root: np.ndarray  # (T, 3) root positions of the final motion
    contacts: np.ndarray | None = None  # (T, 4) foot contacts of the input, when the feet were fixed
    before_fix: np.ndarray | None = None  # raw on the canonical skeleton before the foot fix (when fixed)
    dropped_posture: np.ndarray | None = None  # (63,) the input performer's posture taken off (as much as was taken)
    pace_factor: float = 1.0  # the clip was played at this speed (``--pace``): input and output are warped alike
    _final: np.ndarray | None = field(default=None, repr=False)

    @property
    def final(self) -> np.ndarray:
        """The final positions on the canonical skeleton (feet fixed when asked): exactly the BVH's motion."""
        if self._final is None:
            self._final = _fk(self.quats, self.root)
        return self._final

    @property
    def projected(self) -> np.ndarray:
        """raw on the canonical skeleton (IK, then FK), before any foot fix."""
        return self.final if self.before_fix is None else self.before_fix

    def motion(self, fps: float, source: str = "") -> Motion:
        """The final motion as a canonical clip (Euler ZYX), ready for ``reslgan.mocap.bvh.write``."""
        from reslgan.mocap.motion import from_quaternions

        return from_quaternions(CANONICAL, self.quats, self.root, fps, order="ZYX", source=source)


def _fk(quats: np.ndarray, root: np.ndarray) -> np.ndarray:
    from reslgan.mocap.kinematics import canonical_fk

    return canonical_fk(quats, root)[0]


def load_model(model_path: str | os.PathLike | None = None) -> TrainedModel:
    """The trained GAN model file as a ``TrainedModel`` (ValueError naming the file when it is not one); None: the
    model bundled with reslgan (``reslgan.inference.bundled``)."""
    from reslgan.inference.engine import load_trained

    return load_trained(resolve_model(model_path))


def list_styles(model_path: str | os.PathLike | None = None) -> list[str]:
    """Target styles of a trained model, in its embedding order."""
    return list(load_model(model_path).styles)


def check_style(model: TrainedModel, style: str) -> None:
    """ValueError listing the model's styles when it does not know ``style`` (a name, or a mix of them such as
    ``"old:0.5,tired:0.5"``: ``TrainedModel.style_weights``)."""
    if style in model.styles:
        return
    if ":" not in style:
        raise ValueError(f"unknown style {style!r}; this model knows: {', '.join(model.styles)}")
    model.style_weights(style)


def stylize_features(model: TrainedModel, features: np.ndarray, style: str, *, strength: float = 1.0) -> np.ndarray:
    """Stylised features (T, 66) float64 from unnormalised features (T, 66) (G, then R as the model's mode says);
    ``strength`` scales the change (0: the input, 1: the model, up to 2)."""
    check_style(model, style)
    return model.stylize(np.asarray(features, dtype=np.float64), style, strength)


def bone_length_error(positions: np.ndarray) -> float:
    """Max |bone length - canonical bone length| (m) over frames and bones."""
    from reslgan.data.features import bone_lengths

    return float(np.abs(bone_lengths(positions) - CANONICAL.bone_lengths()[1:]).max())


def _check_clip(positions: np.ndarray, fps: float, model_fps: float) -> np.ndarray:
    positions = np.asarray(positions, dtype=np.float64)
    if abs(float(fps) - float(model_fps)) > 1e-6 * float(model_fps):
        raise ValueError(f"the model runs at {model_fps:g} fps; resample the clip first (got {fps:g} fps)")
    if positions.ndim != 3 or positions.shape[1:] != (len(CANONICAL), 3) or positions.shape[0] < 2:
        raise ValueError(f"positions must be (T >= 2, {len(CANONICAL)}, 3), got {positions.shape}")
    return positions


def finish_clip(positions: np.ndarray, raw: np.ndarray, fps: float, *, fix_feet: bool = True,
                dropped: np.ndarray | None = None) -> StylizedClip:  # fmt: skip
    """The exported motion of decoded output positions ``raw`` (T, 21, 3) for the input ``positions``.

    One IK onto the canonical skeleton; with ``fix_feet`` the feet are then pinned during the input's contacts
    (``reslgan.inference.footfix``, pins following the input foot) and the legs of that IK re-solved onto the fix
    (``kinematics.refit_chain``: the fix keeps canonical bone lengths, so this reproduces it exactly).
    ``dropped`` (63,): the posture taken off the input's pose before G, as much of it as was taken (``--posture
    drop`` times the strength); the planted feet are brought to the heights G's input had, not back to the
    input's own. Why: a CMU performer's ankles sit 2-5 cm lower over the same toes than the neutral training
    walks'; pulled back down under G's output hips, the legs straightened and old lost its knee bend (CMU 12_01
    into old, seed 0: mean knee angle 138 degrees in G's output, 157 after the fix; 141 with this and the pin at
    the mean).
    """
    from reslgan.data import features
    from reslgan.inference import footfix
    from reslgan.mocap.kinematics import inverse_kinematics, refit_chain

    if not np.isfinite(raw).all():
        raise ValueError("the model produced NaN or infinite values; the model file may be broken")
    quats, root = inverse_kinematics(raw)
    if not fix_feet:
        return StylizedClip(positions, raw, quats, root, dropped_posture=dropped)
    projected = _fk(quats, root)
    contacts = features.foot_contacts(positions, fps)
    reference = np.array(positions, dtype=np.float64)
    if dropped is not None:  # the heights G's input was given: where its planted feet should stand
        reference[..., 1] -= np.asarray(dropped, dtype=np.float64).reshape(-1, 3)[:, 1]
    fixed = footfix.fix_foot_contacts(projected, contacts, fps, reference=reference)
    quats = refit_chain(quats, root, fixed, footfix.LEG_JOINTS)
    return StylizedClip(positions, raw, quats, root, contacts, projected, dropped_posture=dropped)


def stylize_clips(
    model: TrainedModel, clips: list[np.ndarray], fps: float, styles: list[str], options: StylizeOptions = DEFAULT,
) -> list[StylizedClip]:
    """Stylise canonical clips (each (T_i, 21, 3), at the model's ``fps``), clip i into ``styles[i]``, the
    networks running on all of them together (``TrainedModel.stylize_many``); see ``finish_clip``.

    ``options.strength`` scales the change from the input (0: the input, 1: the model, up to 2). ``options.pace``:
    ``keep`` the input's timing, ``style`` the style's walking pace, or a playback speed: G runs at the performer's
    own pace, and its output and the input are then time-warped as a whole (``reslgan.inference.pace``), so a clip's
    ``input`` is the warped one and its frame count may change; the foot fix follows the warped input.
    ``options.posture``: ``drop`` (default) takes the input performer's own posture (``posture.performer_posture``)
    off its pose before G, so the output stands as the style does; ``keep`` adds the style's change to the input's
    own posture. The dropped posture is part of the change the strength scales (strength 0 is still the input
    exactly)."""
    from reslgan.data import features

    for style in styles:
        check_style(model, style)
    strength, fix_feet = options.strength, options.fix_feet
    inputs = [_check_clip(p, fps, model.fps) for p in clips]
    factors = [pace_factor(options.pace, s, model.paces if s in model.styles else {s: model.pace_of(s)})
               for s in styles]  # fmt: skip
    feats = [features.encode(p, fps) for p in inputs]
    offsets = [performer_posture(f, model.reference, options.posture) for f in feats]
    shifted = [_shift_pose(f, o, -1.0) for f, o in zip(feats, offsets, strict=True)]
    if options.shaped:  # posture, dynamics and body parts each get their share of the change, on the rotations
        weights = options.joint_weights()
        fulls = model.stylize_many(shifted, list(styles), 1.0)
        raws = [_shaped(p, features.decode(out, fps, features.root_start(p, fps)), options, weights)
                for p, out in zip(inputs, fulls, strict=True)]  # fmt: skip
        kept = options.posture_share * np.repeat(weights, 3)  # how much of the dropped posture stays dropped
    else:
        outs = model.stylize_many(shifted, list(styles), strength)
        if strength != 1.0:  # the network's change was scaled from the shifted input: scale the shift alike
            outs = [_shift_pose(out, None if o is None else (1.0 - strength) * o, 1.0)
                    for out, o in zip(outs, offsets, strict=True)]  # fmt: skip
        raws = [features.decode(out, fps, features.root_start(p, fps)) for p, out in zip(inputs, outs, strict=True)]
        kept = np.full(features.N_POSE, strength)
    # G runs at the performer's own pace; its output and the input are played at the style's pace after it
    clips = [warp(p, factor) for p, factor in zip(inputs, factors, strict=True)]
    raws = [warp(r, factor) for r, factor in zip(raws, factors, strict=True)]
    done = [finish_clip(p, r, fps, fix_feet=fix_feet, dropped=None if o is None else kept * o)
            for p, r, o in zip(clips, raws, offsets, strict=True)]  # fmt: skip
    for clip, factor in zip(done, factors, strict=True):
        clip.pace_factor = factor
    return done


def _shaped(positions: np.ndarray, full: np.ndarray, options: StylizeOptions, weights: np.ndarray) -> np.ndarray:
    """Positions (T, 21, 3) on the canonical bones: the input ``positions`` plus the model's full change ``full``
    (decoded positions) split by ``options`` into posture and dynamics, joint by joint (``inference.shape``)."""
    from reslgan.mocap.kinematics import inverse_kinematics

    q_in, root_in = inverse_kinematics(positions)
    q_out, root_out = inverse_kinematics(full)
    q, root = shape.shaped_motion(q_in, root_in, q_out, root_out, options.posture_share, options.dynamics_share,
                                  weights)  # fmt: skip
    return _fk(q, root)


def _shift_pose(features: np.ndarray, offset: np.ndarray | None, scale: float) -> np.ndarray:
    """``features`` (T, 66) with ``scale`` x ``offset`` (63,) added to every frame's pose channels (``features``
    itself when there is no offset)."""
    if offset is None:
        return features
    out = np.array(features, dtype=np.float64)
    out[:, : offset.shape[0]] += scale * offset
    return out


def stylize_clip(
    model: TrainedModel, positions: np.ndarray, fps: float, style: str, options: StylizeOptions = DEFAULT
) -> StylizedClip:
    """Stylise canonical positions (T, 21, 3) at the model's ``fps``: ``stylize_clips`` of one clip."""
    return stylize_clips(model, [positions], fps, [style], options)[0]


def stylize_positions(
    model: TrainedModel, positions: np.ndarray, fps: float, style: str, options: StylizeOptions = DEFAULT, *,
    canonical: bool = True,
) -> np.ndarray:  # fmt: skip
    """Stylised positions (T, 21, 3) of canonical input positions at the model's ``fps``.

    ``canonical=True`` (default): on the canonical skeleton, exactly what ``stylize_file`` exports with
    ``rig="canonical"``; ``False``: the decoded network output as it is (bone lengths not fixed, no foot fix).
    """
    if not canonical:
        options = replace(options, fix_feet=False)
    clip = stylize_clip(model, positions, fps, style, options)
    return clip.final if canonical else clip.raw


def read_input(
    in_bvh: str | os.PathLike, fps: float, *, skeleton: str | os.PathLike = "auto", fps_in: float | None = None
) -> tuple[Retargeted, bool]:
    """Read and retarget a BVH at ``fps`` (``retarget.load_canonical``); returns (Retargeted, dropped_tpose)."""
    from reslgan.mocap.retarget import load_canonical

    result = load_canonical(in_bvh, skeleton, fps, fps_in)
    return result, result.dropped_tpose


def output_motion(
    clip: StylizedClip, model_fps: float, target: Retargeted, options: StylizeOptions = DEFAULT
) -> Motion:
    """The final motion of ``clip`` as a clip to write: on the rig of ``target`` (the input it was made from)
    at the input's frame time (``options.rig == "own"``), or on the canonical skeleton (Euler ZYX) at the model's
    rate; ``options.fps`` resamples either."""
    from reslgan.mocap.kinematics import resample
    from reslgan.mocap.motion import from_quaternions
    from reslgan.mocap.own_rig import on_own_rig

    source = target.rig.motion.source if target.rig is not None else ""
    if options.rig == "own":
        return on_own_rig(target, clip.quats, clip.root, clip.input, model_fps, factor=clip.pace_factor,
                          out_fps=options.fps)  # fmt: skip
    motion = clip.motion(model_fps, source=source)
    out_fps = float(options.fps or model_fps)
    if abs(out_fps - model_fps) > 1e-6 * out_fps:
        quats, root = resample(clip.quats, clip.root, model_fps, out_fps)
        motion = from_quaternions(CANONICAL, quats, root, out_fps, order="ZYX", source=source)
    return motion


def clip_report(
    clip: StylizedClip, motion: Motion, target: Retargeted, dropped: bool, style: str, in_bvh: Path, out_bvh: Path,
    model_fps: float, options: StylizeOptions, seconds: float,
) -> StylizeReport:  # fmt: skip
    from reslgan.data import features

    return StylizeReport(
        input=str(in_bvh), output=str(out_bvh), style=style, family=target.family, rig=options.rig,
        joints=motion.n_joints,
        frames=motion.n_frames,
        fps=float(motion.fps), seconds=seconds, raw_bone_error_m=bone_length_error(clip.raw),
        skating_input=features.skating(clip.input, model_fps)[0],
        skating_before=features.skating(clip.projected, model_fps)[0],
        skating_after=features.skating(clip.final, model_fps)[0] if options.fix_feet else None,
        contacts_kept=features.contacts_kept(clip.input, clip.final, model_fps), dropped_tpose=dropped,
        posture_m=None if clip.dropped_posture is None else offset_size(clip.dropped_posture),
    )  # fmt: skip


@dataclass
class FileJob:
    """One input BVH and the output file of each style it goes into."""

    input: Path
    outputs: dict[str, Path]


def stylize_files(
    model: TrainedModel, jobs: list[FileJob], options: StylizeOptions = DEFAULT
) -> tuple[list[tuple[StylizedClip, StylizeReport]], list[tuple[Path, Exception]]]:
    """read -> ``stylize_clips`` -> ``output_motion`` -> BVH for many inputs, each into its styles, the networks
    running on all of them at once. Returns (clip, report) per written file and (input, error) per input that
    failed (an unreadable BVH, an unknown skeleton, a clip too short): one bad input never stops the others."""
    from reslgan.mocap import bvh
    from reslgan.mocap.bvh import BVHError
    from reslgan.mocap.retarget import RetargetError

    expected = (BVHError, RetargetError, ValueError, OSError)
    failed: list[tuple[Path, Exception]] = []
    read: list[tuple[FileJob, Retargeted, bool, float]] = []
    for job in jobs:
        t0 = time.perf_counter()
        try:
            target, dropped = read_input(job.input, model.fps, skeleton=options.skeleton, fps_in=options.fps_in)
            _check_clip(target.positions, model.fps, model.fps)
        except expected as exc:
            failed.append((job.input, exc))
            continue
        read.append((job, target, dropped, time.perf_counter() - t0))
    items = [(k, style) for k, (job, *_) in enumerate(read) for style in job.outputs]
    t0 = time.perf_counter()
    clips = stylize_clips(model, [read[k][1].positions for k, _ in items], model.fps, [s for _, s in items], options)
    share = (time.perf_counter() - t0) / max(1, len(items))  # the batched network time, shared out per file
    done: list[tuple[StylizedClip, StylizeReport]] = []
    bad: set[int] = set()
    for (k, style), clip in zip(items, clips, strict=True):
        job, target, dropped, t_read = read[k]
        if k in bad:
            continue
        t1 = time.perf_counter()
        out = job.outputs[style]
        try:
            motion = output_motion(clip, model.fps, target, options)
            out.parent.mkdir(parents=True, exist_ok=True)
            bvh.write(motion, out)
        except expected as exc:
            failed.append((job.input, exc))
            bad.add(k)
            continue
        seconds = time.perf_counter() - t1 + share + t_read / len(job.outputs)
        done.append((clip, clip_report(clip, motion, target, dropped, style, job.input, out, model.fps, options,
                                       seconds)))  # fmt: skip
    return done, failed


def stylize_file(
    model_path: str | os.PathLike | None,
    style: str,
    in_bvh: str | os.PathLike,
    out_bvh: str | os.PathLike,
    options: StylizeOptions = DEFAULT,
    *,
    preview: str | os.PathLike | None = None,
    model: TrainedModel | None = None,
) -> StylizeReport:
    """Stylise one BVH file into ``out_bvh`` (written atomically), as ``options`` say (``StylizeOptions``): on
    the input's own rig by default (its joints, OFFSETs, CHANNELS and frame time) or the canonical 21-joint
    skeleton (Euler ZYX). preview: also write a side-by-side GIF (input | output). ``model_path`` None: the
    bundled model. ``model``: an already loaded model (then ``model_path`` is only named in messages). Raises
    BVHError for an unreadable BVH, RetargetError for an unknown skeleton, ValueError for an unknown style or a
    file that is not a model.
    """
    t0 = time.perf_counter()
    model = load_model(model_path) if model is None else model
    check_style(model, style)  # fail before reading the BVH
    if preview is not None:
        from reslgan.inference.preview import preview_targets

        preview_targets(preview)  # an unwritable preview path fails before any work
    in_bvh, out_bvh = Path(in_bvh), Path(out_bvh)
    done, failed = stylize_files(model, [FileJob(in_bvh, {style: out_bvh})], options)
    if failed:
        raise failed[0][1]
    clip, report = done[0]
    if preview is not None:
        from reslgan.inference.preview import write_preview

        written = write_preview(clip.input, clip.final, model.fps, preview, title=f"{in_bvh.name} -> {style}")
        report.previews = [str(p) for p in written]
    report.seconds = time.perf_counter() - t0
    return report


def stylize_motion(
    model: TrainedModel, motion: Motion, style: str, options: StylizeOptions = DEFAULT
) -> tuple[Motion, StylizedClip]:
    """``stylize_file`` for a clip already in memory (a tool that holds a ``Motion``, e.g. read from a scene):
    the stylised clip, on its own rig or the canonical one as ``options.rig`` says, and every stage of it on the
    canonical skeleton. Same options, defaults and errors as ``stylize_file``."""
    from reslgan.mocap.retarget import canonical_clip

    check_style(model, style)
    target = canonical_clip(motion, options.skeleton, model.fps, options.fps_in)
    clip = stylize_clips(model, [_check_clip(target.positions, model.fps, model.fps)], model.fps, [style],
                         options)[0]  # fmt: skip
    return output_motion(clip, model.fps, target, options), clip
