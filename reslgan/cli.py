"""The ``reslgan`` command line: check single files from outside the workflow, and stylize BVH.

Every subcommand prints ``error: FILE:LINE: what was wrong`` (line where it applies) on stderr and
exits 2 on bad input, never a traceback. Heavy modules (torch) are imported only by the
subcommands that need them.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

EXIT_BAD_INPUT = 2


def _cmd_inspect(args: argparse.Namespace) -> int:
    from reslgan.mocap import bvh, retarget

    motion = bvh.read(args.file)
    joint_map = None
    try:
        family, joint_map = retarget.resolve_skeleton(args.skeleton, motion.skeleton)
        missing = retarget.missing_joints(motion.skeleton, joint_map)
        if missing:
            raise retarget.RetargetError(f"missing {', '.join(missing)}", missing=tuple(missing))
    except retarget.RetargetError as exc:
        hint = "(pass a joint map with --skeleton)"
        family, joint_map = f"unknown {hint}", None
        if exc.closest:  # a near miss: say which family and which canonical joints were not found
            family = f"unknown, closest {exc.closest}, missing {', '.join(exc.missing)} {hint}"
        elif exc.missing:
            family = f"{args.skeleton} lacks {', '.join(exc.missing)} {hint}"
    n_channels = sum(len(c) for c in motion.channels)
    print(f"file:     {args.file}")
    print(f"joints:   {motion.n_joints} ({n_channels} channels, {len(motion.skeleton.end_sites)} end sites)")
    print(f"frames:   {motion.n_frames}")
    print(f"fps:      {motion.fps:g} ({motion.n_frames / motion.fps:.2f} s)")
    print(f"skeleton: {family}")
    print("names:    " + ", ".join(motion.skeleton.names))
    if joint_map is not None:
        _print_rig_roles(motion, joint_map)
    return 0


def _print_rig_roles(motion, joint_map: dict[str, str]) -> None:
    """How ``reslgan stylize`` writes a result back on this rig (``own_rig.rig_roles``)."""
    from reslgan.mocap.own_rig import rig_roles

    roles = rig_roles(motion, joint_map)
    names = motion.skeleton.names
    print("on its own rig (reslgan stylize's default):")
    print("  mapped: " + ", ".join(f"{canon}={joint}" for canon, joint in roles.mapped.items()))
    shared = ", ".join(f"{joint} (turns with {canon})" for joint, canon in roles.shared.items())
    print(f"  collapsed chains: {shared or 'none'}")
    print(f"  kept as they are ({len(roles.kept)}): " + (", ".join(roles.kept) or "none"))
    print(f"  path carried by: {names[roles.mover]}")


def _cmd_features(args: argparse.Namespace) -> int:
    from reslgan.common.atomic import atomic_output
    from reslgan.data import features
    from reslgan.mocap import retarget
    from reslgan.mocap.skeleton import CANONICAL

    result = retarget.load_canonical(args.file, args.skeleton, args.fps)
    positions = result.positions
    with atomic_output(args.output) as tmp, open(tmp, "wb") as fh:
        np.savez(
            fh,
            features=features.encode(positions, args.fps).astype(np.float32),
            positions=positions.astype(np.float32),
            contacts=features.foot_contacts(positions, args.fps),
            start=features.root_start(positions, args.fps),
            joint_names=np.array(CANONICAL.names),
            parents=CANONICAL.parents,
            offsets=CANONICAL.offsets,
            fps=np.float64(args.fps),
            family=np.array(result.family),
        )
    print(f"{args.output}: {len(positions)} frames at {args.fps:g} fps, skeleton {result.family}")
    return 0


def _cmd_reconstruct(args: argparse.Namespace) -> int:
    from reslgan.data import features
    from reslgan.mocap import bvh, kinematics

    path = Path(args.input)
    try:
        data = np.load(path, allow_pickle=False)
        feats, fps = data["features"].astype(np.float64), float(data["fps"])
        start = data["start"] if "start" in data else None
    except (OSError, ValueError, KeyError) as exc:
        raise ValueError(f"{path}: not a features file written by 'reslgan features' ({exc})") from None
    if feats.ndim != 2 or feats.shape[1] != 66:
        raise ValueError(f"{path}: features must be (T, 66), got {feats.shape}")
    positions = features.decode(feats, fps, start)
    bvh.write(kinematics.positions_to_motion(positions, fps, source=str(path)), args.output)
    print(f"{args.output}: {len(positions)} frames at {fps:g} fps on the canonical 21-joint skeleton")
    return 0


def _cmd_download(args: argparse.Namespace) -> int:
    from reslgan.data import download

    rows = download.download_trials(
        args.trials, args.source, Path(args.out), Path(args.lock), on_bad_input=args.on_bad_input
    )
    for row in rows:
        print(f"{row['trial']}\t{row['status']}\t{row.get('path', '')}")
    return 0 if all(r["status"] != "rejected" for r in rows) else EXIT_BAD_INPUT


def _cmd_synth(args: argparse.Namespace) -> int:
    from reslgan.data import synthetic

    spec = {"clips_per_style": args.clips_per_style, "styles": args.styles, "actions": args.actions,
            "seconds": args.seconds}  # fmt: skip
    rows = synthetic.write_dataset(Path(args.out), spec, seed=args.seed)
    print(f"{args.out}: {len(rows)} synthetic clips, labels in {Path(args.out) / 'labels.tsv'}")
    return 0


def _cmd_stylize(args: argparse.Namespace) -> int:
    from reslgan.inference import batch, stylize
    from reslgan.inference.options import StylizeOptions

    if args.list_styles:
        model = stylize.load_model(args.model)
        for style in model.styles:
            print(style)
        if args.model is None:  # the bundled model: say what it was trained on and its licence
            record = model.record.extra.get("release", {})
            print(f"(the bundled model: {record.get('data', {}).get('train_clips', '?')} training clips, commit "
                  f"{str(record.get('commit', '?'))[:12]}; licence: {record.get('licence', 'unknown')})",
                  file=sys.stderr)  # fmt: skip
        return 0
    if not args.inputs or not args.output or not (args.style or args.mix):
        raise ValueError("stylize needs --style STYLE (or --mix), input BVH file(s) or folder(s) and -o OUT (or "
                         "--list-styles)")  # fmt: skip
    styles = list(dict.fromkeys((args.style or []) + (args.mix or [])))
    out = Path(args.output)
    options = StylizeOptions(fix_feet=args.fix_feet, strength=args.strength, pace=args.pace, posture=args.posture,
                             rig=args.rig, skeleton=args.skeleton, fps=args.fps,
                             posture_strength=args.posture_strength, dynamics_strength=args.dynamics_strength,
                             parts=args.parts)  # fmt: skip
    single = len(args.inputs) == 1 and len(styles) == 1 and Path(args.inputs[0]).is_file() and (
        out.suffix.lower() == ".bvh" and not out.is_dir())  # fmt: skip
    if single:
        report = stylize.stylize_file(args.model, styles[0], args.inputs[0], out, options, preview=args.preview)
        print(report.summary())
        return 0
    if args.preview:
        raise ValueError("--preview works with one input file and one style (OUT.bvh); leave it out for batches")
    if out.suffix.lower() == ".bvh":
        raise ValueError(f"{out}: with several inputs or styles, -o is an output folder (files go to "
                         "OUT/<style>/<input name>.bvh)")  # fmt: skip
    def report_error(path: str, message: str) -> None:
        try:
            from tqdm import tqdm
        except ImportError:  # the inference install has no tqdm (and no bar to write around)
            print(f"error: {message}", file=sys.stderr)
            return
        tqdm.write(f"error: {message}", file=sys.stderr)

    result = batch.stylize_batch(args.model, styles, args.inputs, out, options, on_error=report_error,
                                 jobs=args.jobs)  # fmt: skip
    seconds = max(result.seconds, 1e-9)
    print(f"{out}: {len(result.reports)} file(s) written ({len(styles)} style(s)), {len(result.failed)} input(s) "
          f"failed; {result.frames} frames in {result.seconds:.1f} s ({result.motion_seconds / seconds:.0f}x "
          "real time)")  # fmt: skip
    return EXIT_BAD_INPUT if result.failed else 0


def _cmd_add_style(args: argparse.Namespace) -> int:
    from reslgan.train.add_style import add_style

    result = add_style(args.model, args.name, args.clips, args.output, steps=args.steps, seed=args.seed, lr=args.lr,
                       posture_lr=args.posture_lr, skeleton=args.skeleton, action=args.action, replace=args.replace,
                       threads=args.threads, init=args.init)  # fmt: skip
    for note in result.clips.skipped:
        print(f"warning: {note}", file=sys.stderr)
    print(result.summary())
    return 0


def _cmd_judge(args: argparse.Namespace) -> int:
    from reslgan.data import features
    from reslgan.evaluate.classifiers import Ensemble, load_classifier
    from reslgan.evaluate.judges import load_judges
    from reslgan.mocap import retarget

    if bool(args.classifier) == bool(args.judges):
        raise ValueError("give --classifier FILE (one or more times) or --judges DIR, not both or neither")
    if args.judges:
        judge, source = getattr(load_judges(Path(args.judges)), args.kind), f"{args.judges} ({args.kind})"
    else:
        judge, source = Ensemble([load_classifier(Path(c)) for c in args.classifier]), ", ".join(args.classifier)
    first = judge.members[0]
    fps = float(first.meta.get("fps", 60.0))
    print(f"{source}: {judge.label} judge of {len(judge.members)} classifier(s) ({first.meta.get('channels', 'all')} "
          f"channels) over {', '.join(judge.classes)}, {first.window}-frame windows at {fps:g} fps")  # fmt: skip
    for path in args.files:
        target = retarget.load_canonical(path, args.skeleton, fps)
        name, probs = judge.predict_clip(features.encode(target.positions, fps))
        top = sorted(zip(judge.classes, probs, strict=True), key=lambda cp: -cp[1])[:3]
        print(f"{path}\t{name}\t" + "  ".join(f"{c} {p:.2f}" for c, p in top))
    return 0


def _cmd_convert_model(args: argparse.Namespace) -> int:
    try:
        import torch  # noqa: F401  (the torch-era format is a torch.save pickle: only torch reads it)
    except ImportError:
        raise ValueError(f"{args.file}: convert-model reads torch-era model files and needs torch "
                         "(pip install 'reslgan[train]')") from None  # fmt: skip
    from reslgan.inference.model_file import FORMAT, is_npz_model_file, load_model_file
    from reslgan.train.models.torch_io import convert_model

    if is_npz_model_file(args.file):
        raise ValueError(f"{args.file}: already a {FORMAT} (npz) model file; nothing to convert")
    if Path(args.file).resolve() == Path(args.output).resolve():
        raise ValueError(f"{args.output}: the output must not be the input file")
    out = convert_model(args.file, args.output)
    record, gen, ref = load_model_file(out)  # read back what was written, as stylize will
    print(f"{out}: {FORMAT} v{record.version}, variant {record.variant}, {len(record.styles)} styles "
          f"({', '.join(record.styles)}), {len(gen)} generator and {len(ref)} refine arrays")  # fmt: skip
    return 0


def _skeleton_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--skeleton", default="auto", help="auto (detect), a family name, or a joint-map YAML file")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="reslgan",
        description="Res-LGAN motion style transfer: inspect, convert and stylize BVH files. "
        "The full pipeline (download → shards → training → evaluation) runs with snakemake; see README.md.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("inspect", help="print joints, frames, fps and skeleton family of a BVH file",
                       description="Parse a BVH file and print its joints, frames, fps and detected skeleton family, "
                       "and how a stylized result is written back on its rig: which joints the joint map names, "
                       "which chains it collapses (their joints turn as one), which joints are kept as they are "
                       "(fingers, twist bones, props: the input's rotations) and which joint carries the path.")
    p.add_argument("file", help="BVH file")
    _skeleton_option(p)
    p.set_defaults(func=_cmd_inspect)

    p = sub.add_parser("features", help="BVH → 66-value features, canonical positions and contacts (.npz)",
                       description="Retarget a BVH file onto the canonical 21-joint skeleton and write features "
                       "(T,66), positions (T,21,3) in metres, foot contacts (T,4) and the skeleton to an .npz file.")
    p.add_argument("file", help="BVH file")
    p.add_argument("-o", "--output", required=True, help="output .npz")
    _skeleton_option(p)
    p.add_argument("--fps", type=float, default=60.0, help="output frame rate (default 60)")
    p.set_defaults(func=_cmd_features)

    p = sub.add_parser("reconstruct", help="features .npz → BVH on the canonical skeleton",
                       description="Integrate the root velocities of a features file back to world positions, "
                       "solve IK onto the canonical skeleton and write a BVH file.")
    p.add_argument("input", help=".npz written by 'reslgan features'")
    p.add_argument("-o", "--output", required=True, help="output .bvh")
    p.set_defaults(func=_cmd_reconstruct)

    p = sub.add_parser("download", help="download CMU BVH trials (checksummed, retrying, locked)",
                       description="Download CMU trials from a URL template or a local mirror folder.")
    p.add_argument("trials", nargs="+", help="trial ids such as 07_01 137_16")
    p.add_argument("--source", required=True, help="URL template with {subject} and {trial}, or a mirror folder")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--lock", required=True, help="lock file (sha256 and size per trial)")
    p.add_argument("--on-bad-input", choices=("skip", "fail"), default="fail")
    p.set_defaults(func=_cmd_download)

    p = sub.add_parser("synth", help="write procedural neutral/tired/zombie walks and runs as CMU-skeleton BVH",
                       description="Write deterministic synthetic BVH clips and a labels.tsv.")
    p.add_argument("out", help="output folder")
    p.add_argument("--clips-per-style", type=int, default=4)
    p.add_argument("--styles", nargs="+", default=["neutral", "tired", "zombie"])
    p.add_argument("--actions", nargs="+", default=["walk", "run"])
    p.add_argument("--seconds", type=float, default=6.0)
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=_cmd_synth)

    p = sub.add_parser("judge", help="which style (or action) a trained judge reads in BVH files",
                       description="Classify BVH files with the judges the evaluation grades by (the workflow's "
                       "results/judges/, an ensemble of classifiers per judge) or with classifier files: the "
                       "predicted class and the three most likely classes with their mean probabilities, one line "
                       "per file.")
    p.add_argument("files", nargs="+", metavar="FILE", help="BVH file(s), e.g. stylize outputs")
    p.add_argument("--judges", help="a judges folder (results/judges/, or an evaluation's classifiers/)")
    p.add_argument("--kind", default="style", choices=("style", "style_pose", "action"),
                   help="which judge of --judges (default: style)")
    p.add_argument("--classifier", action="append", default=[],
                   help="a classifier file (repeat it to judge by several together)")
    _skeleton_option(p)
    p.set_defaults(func=_cmd_judge)

    from reslgan.inference.options import RIGS
    from reslgan.inference.posture import MAX_PERFORMER_OFFSET_M, POSTURE_MODES

    p = sub.add_parser("stylize", help="stylize neutral BVH files into target styles",
                       description="Run a trained Res-LGAN model on BVH files the data stages accept (any supported "
                       "skeleton, any length) and write the stylized motion as BVH on the input's own rig: its joint "
                       "names, hierarchy, OFFSETs, CHANNELS and frame time; joints the style does not reach (fingers, "
                       "twist bones, props) keep the input's rotations (--rig canonical: the canonical 21-joint "
                       "skeleton instead). The input's root path, speed and foot contacts are kept. One input and one "
                       "style: -o OUT.bvh. "
                       "Several inputs (files or folders, searched for *.bvh) or styles: -o OUTDIR, files go to "
                       "OUTDIR/<style>/<input name>.bvh; a bad input is reported and skipped, and the exit status is "
                       "2 at the end if any failed.")
    p.add_argument("inputs", nargs="*", metavar="INPUT", help="input BVH file(s) or folder(s)")
    p.add_argument("--model", default=None,
                   help="trained GAN model file (e.g. results/models/gan_full.npz); default: the model bundled with "
                        "reslgan, trained on the shared data, almost all of it Bandai-Namco-Research-Motiondataset "
                        "(CC BY-NC 4.0: its outputs are for non-commercial use only; reslgan stylize --list-styles "
                        "and the README say more)")
    p.add_argument("--style", action="append", help="target style (repeat for several; see --list-styles)")
    p.add_argument("--mix", action="append", metavar="STYLE:W,...",
                   help="a blend of styles through the model's own style code, e.g. old:0.5,tired:0.5 (weights "
                        "scaled to sum to 1; old:1 is --style old); repeat for several, with or without --style")
    p.add_argument("-o", "--output", help="output BVH (one input, one style) or output folder")
    _skeleton_option(p)
    p.add_argument("--rig", choices=RIGS, default="own",
                   help="what the output is written on: 'own' (default) the input's skeleton, 'canonical' the "
                        "canonical 21-joint skeleton the model works on (reslgan inspect FILE shows how a rig maps)")
    p.add_argument("--fps", type=float, default=None,
                   help="output frame rate (default: the input's on its own rig, the model's with --rig canonical)")
    p.add_argument("--preview", help="write a side-by-side GIF (input | output); one input and one style only")
    p.add_argument("--pace", default="keep", metavar="keep|style|X",
                   help="timing: keep the input's (default: its velocities are kept), 'style' to play the whole clip "
                        "at the style's walking pace measured on its training data (e.g. old ~0.7), or a playback "
                        "speed X; the path stays the same curve and the steps keep their order")
    p.add_argument("--posture", choices=POSTURE_MODES, default="drop",
                   help="the input performer's own way of standing (its mean pose against the model's neutral motion "
                        "at the same speed): 'drop' it so the output stands as the style does (default), or 'keep' it "
                        f"under the style's change. Offsets over {MAX_PERFORMER_OFFSET_M * 100:g} cm per joint are "
                        "another motion and always kept")  # fmt: skip
    p.add_argument("--strength", type=float, default=1.0, metavar="S",
                   help="how much of the style's change to apply: 0 = the input exactly, 1 = the model (default), "
                        "up to 2; lower trades style for content (velocities, feet, smoothness)")
    p.add_argument("--posture-strength", type=float, default=None, metavar="P",
                   help="how much of the style's posture (each joint's mean rotation change over the clip: a "
                        "stoop, a lean) to apply, 0 to 2 (default: --strength)")
    p.add_argument("--dynamics-strength", type=float, default=None, metavar="D",
                   help="how much of the rest of the change (how it moves: a sway, a swing) to apply, 0 to 2 "
                        "(default: --strength)")
    p.add_argument("--parts", default=None, metavar="REGIONS",
                   help="the style on some body regions only: regions (upper, lower, spine, arms, legs; e.g. "
                        "upper, or arms,spine) or weights (e.g. legs=0,arms=1: the rest 1); a region left out "
                        "keeps the input's motion exactly (legs: the hips too)")
    p.add_argument("--fix-feet", action=argparse.BooleanOptionalAction, default=True,
                   help="lock the feet during the input's contacts, on its floor (default on; --no-fix-feet: off)")
    p.add_argument("--jobs", "-j", type=int, default=min(2, os.cpu_count() or 1),
                   help="worker processes for several inputs (default: 2, or 1 on a 1-CPU machine); the files are "
                   "the same for any number")
    p.add_argument("--list-styles", action="store_true", help="print the styles the model knows and exit")
    p.set_defaults(func=_cmd_stylize)

    # torch-free: the parser must not import torch
    from reslgan.train import ADD_STYLE_LR, ADD_STYLE_POSTURE_LR, ADD_STYLE_STEPS

    p = sub.add_parser("add-style", help="teach a trained model a new style from a few clips (no retraining)",
                       description="Learn a new style from a few BVH clips of it (any supported skeleton; at least "
                       "one clip as long as one training window, e.g. 2 s for the shared data's models) and write a "
                       "new model file that knows it beside the old styles. Only the new style's rows are learnt (G's "
                       "style embedding and posture prior, D's projection), against the model's own discriminator "
                       "and content losses, on the CPU; every known style's output stays bit for bit the same. "
                       "Needs torch (the train extra) and a model file written by this reslgan's training (it holds "
                       "D and neutral windows).")  # fmt: skip
    p.add_argument("clips", nargs="+", metavar="CLIP", help="BVH clip(s) of the new style, or folder(s) of them")
    p.add_argument("--model", required=True, help="trained GAN model file (results/models/gan_full.npz)")
    p.add_argument("--name", required=True, help="the new style's name (as --style will take it)")
    p.add_argument("-o", "--output", required=True, help="the new model file (.npz)")
    p.add_argument("--steps", type=int, default=ADD_STYLE_STEPS, help="adaptation steps (default %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0): the same seed gives the same file")
    p.add_argument("--lr", type=float, default=ADD_STYLE_LR,
                   help="RMSprop learning rate of the new style's embedding and D's row (default %(default)s)")
    p.add_argument("--posture-lr", type=float, default=ADD_STYLE_POSTURE_LR,
                   help="learning rate of the new style's posture row (default %(default)s: kept at the clips' mean "
                   "pose offset from neutral at the same speed; with the default --lr this matched or beat a learnt "
                   "row for feminine and youthful on the val split; > 0 learns it too, e.g. 0.01)")
    _skeleton_option(p)
    p.add_argument("--action", default="walk", help="what the clips show (default walk: their pace becomes the "
                   "style's --pace style)")  # fmt: skip
    p.add_argument("--init", choices=("nearest", "mean"), default="nearest",
                   help="where the new style's rows start: nearest (default) the rows of the known style whose "
                   "posture offset points most like the clips' (it lifted youthful's pose-only SRA on val from "
                   "0.56-0.67 to 0.89), mean the mean of the known styles' rows")
    p.add_argument("--replace", action="store_true", help="relearn a style the model already knows")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's)")
    p.set_defaults(func=_cmd_add_style)

    p = sub.add_parser("convert-model", help="torch-era GAN model file (.pt) → the torch-free .npz model file",
                       description="Rewrite a GAN model file of the earlier torch format (reslgan-gan-v1, written "
                       "with torch.save) as the npz model file that stylize reads without torch: the same weights "
                       "and the same record, so the outputs are the same. The old file is read with "
                       "torch.load(weights_only=True) and never runs code; the new one is written atomically. "
                       "Needs torch (the train extra); the result works on the numpy-only install.")
    p.add_argument("file", metavar="OLD.pt", help="torch-era model file (reslgan-gan-v1)")
    p.add_argument("-o", "--output", required=True, metavar="NEW.npz", help="output model file (.npz)")
    p.set_defaults(func=_cmd_convert_model)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``reslgan`` console script; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except (ValueError, OSError) as exc:  # BVHError, RetargetError, DownloadError are among these
        print(f"error: {_message(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT


def _message(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.filename:
        return f"{exc.filename}: {exc.strerror}"
    return " ".join(str(exc).split())
