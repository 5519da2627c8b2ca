"""Which of a GAN run's snapshots its model file publishes: the one the judges rate best on the val split.

Why: a GAN does not converge to one point, and the style a run's last step has is partly luck. On the shared
data (seed 0, val) the weight average read old for 89 % of the inputs at step 800 and 33 % at step 1200, the
last step, while the other five styles held from step 500 on; the test split agreed (old 0.85 at step 800, 0.31
at 1200). Training keeps the model every ``gan.select_every`` steps from ``gan.select_from`` of the run on
(``reslgan.train.gan.snapshot_steps``, ordinary model files beside the checkpoints); this module stylises the
val split's neutral walks and turns into every style with each of them, through the same path as ``reslgan
stylize``, and publishes the best: the most outputs the style and pose-only style judges read as their target,
then the higher mean probability of the target, then the later step. The test split is never looked at.

The judges are the evaluation's (the workflow's ``judges`` rule), trained on real clips only; G never trains
against them, it is only chosen by them, as an early stop on val would be.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from reslgan import features, stylize
from reslgan.clips import Clip
from reslgan.evaluate.judges import Judges, load_judges, log_stderr
from reslgan.evaluate.select import clip_names, select_inputs
from reslgan.inference.engine import TrainedModel, load_trained
from reslgan.models import torch_threads
from reslgan.models.record import load_adaptable, load_model_file, save_model
from reslgan.pace import WALK_ACTIONS
from reslgan.shards import load_index
from reslgan.train import checkpoint as ck
from reslgan.train import resolve_config
from reslgan.train.gan import train_gan


@dataclass
class Rating:
    """How the judges read one model's outputs of the val inputs (shares over inputs x styles)."""

    step: int
    style: float  # the style judge's verdict is the target style
    style_pose: float  # the same for the pose-only judge
    probability: float  # the two judges' mean probability of the target style
    per_style: dict[str, list[float]]  # style -> [style, style_pose]

    @property
    def key(self) -> tuple[float, float, int]:
        """What the selection maximises, in this order."""
        return (round((self.style + self.style_pose) / 2, 9), round(self.probability, 9), self.step)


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


def select_snapshot(model_path: Path, index_path: Path, stores: Sequence[Path], judges_dir: Path,
                    split: str = "val") -> dict:  # fmt: skip
    """Rate the snapshots the run of ``model_path`` kept and publish the best as ``model_path`` (atomically), its
    ratings in the record (``extra['selection']``); returns that selection. Without snapshots (``select_every``
    0) the file is left as it is."""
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
    clips = val_inputs(index_path, stores, record.neutral, split)
    if not clips:
        selection = {"split": split, "inputs": 0, "chosen_step": steps[-1],
                     "note": f"no {record.neutral!r} clips in the {split} split: the last step is kept"}  # fmt: skip
        log_stderr(f"{model_path}: {selection['note']}")
    else:
        ratings = [rate(load_trained(paths[s]), clips, judges, s) for s in steps]
        best = max(ratings, key=lambda r: r.key)
        selection = {"split": split, "inputs": len(clips), "chosen_step": best.step,
                     "ratings": [asdict(r) for r in ratings]}  # fmt: skip
        for r in ratings:
            log_stderr(f"{model_path.name} step {r.step}: style {r.style:.2f}, pose-only {r.style_pose:.2f}, "
                 f"p {r.probability:.3f}{'  <- published' if r is best else ''}")  # fmt: skip
    chosen, cgen, cref, cadapt = load_adaptable(paths[selection["chosen_step"]])
    chosen.extra = {**chosen.extra, "selection": selection}
    save_model(model_path, chosen, cgen, cref, cadapt)
    return selection


def train_selected(
    index_path: Path, stats_path: Path, refine_path: Path, out_path: Path, log_path: Path, curve_path: Path,
    cfg: dict, variant: str, seed: int, stores: Sequence[Path], judges_dir: Path | None, device: str = "auto",
    threads: int | None = None,
) -> Path:  # fmt: skip
    """Train a GAN (``reslgan.train.gan.train_gan``), then publish its best snapshot on val (``select_snapshot``);
    ``judges_dir`` None: the run must keep no snapshots (``gan.select_every`` 0)."""
    if judges_dir is None and int(resolve_config(cfg, variant)["gan"]["select_every"]) > 0:
        raise ValueError("gan.select_every > 0 needs the judges (judges_dir) to choose a snapshot")
    train_gan(index_path, stats_path, refine_path, out_path, log_path, curve_path, cfg, variant, seed,
              device=device, threads=threads)  # fmt: skip
    if judges_dir is None:
        return Path(out_path)
    with torch_threads(threads):
        select_snapshot(Path(out_path), Path(index_path), [Path(p) for p in stores], Path(judges_dir))
    return Path(out_path)
