"""Which of a GAN run's snapshots its model file publishes: the latest one whose worst style the judges rate
within a tolerance of the best, on the val and train splits' neutral walks.

Why: a GAN does not converge to one point, and the style a run's last step has is partly luck. On the shared
data (seed 0, val) the weight average read old for 89 % of the inputs at step 800 and 33 % at step 1200, the
last step, while the other five styles held from step 500 on; the test split agreed (old 0.85 at step 800, 0.31
at 1200). Training keeps the model every ``gan.select_every`` steps from ``gan.select_from`` of the run on
(``reslgan.train.gan.snapshot_steps``, ordinary model files beside the checkpoints); this module stylises the
neutral walks and turns of the ``gan.select_splits`` (val and train) into every style with each of them, through
the same path as ``reslgan stylize``, and publishes one. The test split is never looked at.

The rule (``choose``): each snapshot's *worst style* is the lowest, over the styles, share of outputs the style
and pose-only judges read as their target (the goal is every style, and a style lost late in a run is what the
last step gets wrong); the published snapshot is the latest whose worst style is within ``gan.select_tolerance``
(0.05) of the best snapshot's. Why the latest: the outputs' distance to real clips of the style (FMD) falls with
the steps in every run measured, on val as on test, so among snapshots the judges cannot tell apart the latest is
the most realistic; 0.05 is about one standard error of a share over 76 inputs. Why train inputs too: val has 9
neutral walks, too few to tell a snapshot whose old reads 8/9 from one that reads 8/9 on val and 8/13 on test
(seed 0, steps 800 and 900); val and train together are 76 walks of six sources. G saw the train walks only as
content to stylise, never as a style target, and the judges saw them as neutral: a train input is no easier to
read as old than a val one.

The judges are the evaluation's (the workflow's ``judges`` rule), trained on real clips only; G never trains
against them, it is only chosen by them, as an early stop would be.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from reslgan.data import features
from reslgan.data.clips import Clip
from reslgan.data.shards import load_index
from reslgan.evaluate.judges import Judges, load_judges, log_stderr
from reslgan.evaluate.select import clip_names, select_inputs
from reslgan.inference import stylize
from reslgan.inference.engine import TrainedModel, load_trained
from reslgan.inference.model_file import load_adaptable, load_model_file, save_model
from reslgan.inference.pace import WALK_ACTIONS
from reslgan.train import checkpoint as ck
from reslgan.train import resolve_config
from reslgan.train.gan import train_gan
from reslgan.train.models import torch_threads


@dataclass
class Rating:
    """How the judges read one model's outputs of the val inputs (shares over inputs x styles)."""

    step: int
    style: float  # the style judge's verdict is the target style
    style_pose: float  # the same for the pose-only judge
    probability: float  # the two judges' mean probability of the target style
    per_style: dict[str, list[float]]  # style -> [style, style_pose]

    @property
    def worst(self) -> float:
        """The worst style's share of outputs both judges read as the target (the mean share without styles)."""
        shares = [sum(v) / len(v) for v in self.per_style.values()]
        return min(shares) if shares else (self.style + self.style_pose) / 2


def rate(model: TrainedModel, clips: Sequence[Clip], judges: Judges, step: int) -> Rating:
    """Stylise every clip into every style of ``model`` (feet fixed, as ``reslgan stylize``) and judge them."""
    hits: dict[str, list[list[float]]] = {}
    probability = []
    for style in model.styles:
        outs = stylize.stylize_clips(model, [np.asarray(c.positions, np.float64) for c in clips], model.fps,
                                     [style] * len(clips))  # fmt: skip
        for out in outs:
            x = features.encode(out.final, model.fps)
            row = []
            for judge in (judges.style, judges.style_pose):
                name, probs = judge.predict_clip(x)
                row.append(float(name == style))
                probability.append(float(probs[judge.classes.index(style)]) if style in judge.classes else 0.0)
            hits.setdefault(style, []).append(row)
    per_style = {s: np.mean(v, axis=0).tolist() for s, v in hits.items()}
    every = np.concatenate([np.asarray(v) for v in hits.values()])
    return Rating(step, float(every[:, 0].mean()), float(every[:, 1].mean()), float(np.mean(probability)), per_style)


def val_inputs(index_path: Path, stores: Sequence[Path], neutral: str, split: str = "val") -> list[Clip]:
    """The whole neutral walks and turns of ``split`` (the headline's group; every neutral clip of it when it has
    none; no clips when it has no neutral clip), read as the evaluation reads its inputs."""
    index = load_index(index_path)
    if not clip_names(index, split, neutral):
        return []
    clips = select_inputs(index, stores, neutral, None, split).clips
    return [c for c in clips if c.action in WALK_ACTIONS] or clips


def choose(ratings: Sequence[Rating], tolerance: float) -> Rating:
    """The latest rating whose worst style is within ``tolerance`` of the best worst style (module docstring)."""
    if not ratings:
        raise ValueError("no snapshot ratings to choose from")
    best = max(r.worst for r in ratings)
    return max((r for r in ratings if r.worst >= best - tolerance - 1e-9), key=lambda r: r.step)


def selection_inputs(index_path: Path, stores: Sequence[Path], neutral: str, splits: Sequence[str]) -> list[Clip]:
    """``val_inputs`` of each split of ``splits`` in turn; the test split is refused (selection never sees it)."""
    if "test" in splits:
        raise ValueError("a snapshot is never selected on the test split (gan.select_splits: val, train)")
    return [clip for split in splits for clip in val_inputs(index_path, stores, neutral, split)]


def select_snapshot(model_path: Path, index_path: Path, stores: Sequence[Path], judges_dir: Path,
                    splits: Sequence[str] = ("val", "train"), tolerance: float = 0.05) -> dict:  # fmt: skip
    """Rate the snapshots the run of ``model_path`` kept on the neutral walks of ``splits`` and publish the best as
    ``model_path`` (atomically), its ratings in the record (``extra['selection']``); returns that selection.
    Without snapshots (``select_every`` 0) the file is left as it is."""
    model_path = Path(model_path)
    record = load_model_file(model_path)[0]
    steps = [int(s) for s in record.extra.get("snapshot_steps", [])]
    if not steps:
        return {}
    folder = ck.checkpoint_dir(model_path)
    paths = {s: ck.snapshot_path(folder, s) for s in steps}
    absent = [str(p) for p in paths.values() if not p.is_file()]
    if absent:
        raise ValueError(f"{model_path}: the run's snapshots {absent[:3]} are missing; retrain the model")
    judges = load_judges(judges_dir)
    if judges.fps != record.fps:
        raise ValueError(f"{judges_dir}: judges cut at {judges.fps:g} fps, the model runs at {record.fps:g} fps")
    splits = [str(s) for s in splits]
    clips = selection_inputs(index_path, stores, record.neutral, splits)
    if not clips:
        selection = {"splits": splits, "inputs": 0, "chosen_step": steps[-1],
                     "note": f"no {record.neutral!r} clips in the {' or '.join(splits)} split: the last step is "
                             "kept"}  # fmt: skip
        log_stderr(f"{model_path}: {selection['note']}")
    else:
        ratings = [rate(load_trained(paths[s]), clips, judges, s) for s in steps]
        best = choose(ratings, tolerance)
        selection = {"splits": splits, "tolerance": tolerance, "inputs": len(clips), "chosen_step": best.step,
                     "ratings": [asdict(r) for r in ratings]}  # fmt: skip
        for r in ratings:
            log_stderr(
                f"{model_path.name} step {r.step}: worst style {r.worst:.2f}, style {r.style:.2f}, "
                f"pose-only {r.style_pose:.2f}, p {r.probability:.3f}{'  <- published' if r is best else ''}"
            )
    chosen, cgen, cref, cadapt = load_adaptable(paths[selection["chosen_step"]])
    chosen.extra = {**chosen.extra, "selection": selection}
    save_model(model_path, chosen, cgen, cref, cadapt)
    return selection


def train_selected(
    index_path: Path, stats_path: Path, refine_path: Path, out_path: Path, log_path: Path, curve_path: Path,
    cfg: dict, variant: str, seed: int, stores: Sequence[Path], judges_dir: Path | None, device: str = "auto",
    threads: int | None = None,
) -> Path:  # fmt: skip
    """Train a GAN (``reslgan.train.gan.train_gan``), then publish its best snapshot on ``gan.select_splits``
    (``select_snapshot``); ``judges_dir`` None: the run must keep no snapshots (``gan.select_every`` 0)."""
    gc = resolve_config(cfg, variant)["gan"]
    if judges_dir is None and int(gc["select_every"]) > 0:
        raise ValueError("gan.select_every > 0 needs the judges (judges_dir) to choose a snapshot")
    train_gan(index_path, stats_path, refine_path, out_path, log_path, curve_path, cfg, variant, seed,
              device=device, threads=threads)  # fmt: skip
    if judges_dir is None:
        return Path(out_path)
    with torch_threads(threads):
        select_snapshot(Path(out_path), Path(index_path), [Path(p) for p in stores], Path(judges_dir),
                        gc["select_splits"], float(gc["select_tolerance"]))  # fmt: skip
    return Path(out_path)
