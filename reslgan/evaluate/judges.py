"""The judges of an evaluation: style, pose-only style and action classifiers trained on real windows.

Each judge is an ``Ensemble`` of classifiers trained with the seeds ``evaluate.judge_seeds`` (not the seed of
the models being judged, so every training seed of the seed table is graded by the same judges), on the train
split (early stop on the val split), tested on real test windows. ``style_pose`` sees no root velocities, so an
output that only changed its speed cannot pass for a style (see ``reslgan.evaluate.classifiers``). The action
judge sees no root velocities either, and reads each window's action as ``reslgan.evaluate.actions`` labels it
(walk, turn left, turn right, run, ...): stylization keeps the input's root exactly, so a judge that read the
turning rate would call every output's turn kept; what stylization can lose is the body's turn (its lean into the
curve, where it faces), and that is what this judge has to read.

The workflow trains them once per data set (rule ``judges``, ``train_judge_files``) and every evaluation loads
them (``load_judges``); ``evaluate`` called without a judges folder trains its own into ``classifiers/``.
Files: ``<name>.pt`` (the first seed's, what ``reslgan judge`` reads), ``<name>-<k>.pt`` for the k-th further
seed, and ``judges.json`` (seeds, frame rate, each ensemble's accuracy on the real test windows).
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from reslgan.common import config
from reslgan.common.atomic import write_text
from reslgan.data.shards import SPLITS, load_stats, load_windows
from reslgan.evaluate.actions import window_actions
from reslgan.evaluate.classifiers import Ensemble, load_classifier, save_classifier, train_classifier
from reslgan.train.models import torch_threads

#: name -> (label column, input channels)
JUDGES = {"style": ("style", "all"), "style_pose": ("style", "pose"), "action": ("action", "pose")}
INDEX_FILE = "judges.json"


@dataclass
class Judges:
    """The three judges with their real test accuracies (name -> accuracy dict)."""

    style: Ensemble
    style_pose: Ensemble
    action: Ensemble
    accuracy: dict[str, dict]
    seeds: list[int]
    fps: float


def member_file(name: str, k: int) -> str:
    """The file of the k-th seed's classifier of judge ``name``."""
    return f"{name}.pt" if k == 0 else f"{name}-{k}.pt"


def judge_seeds(ecfg: Mapping) -> list[int]:
    seeds = [int(s) for s in ecfg["judge_seeds"]]
    if not seeds or len(set(seeds)) != len(seeds):
        raise ValueError(f"evaluate.judge_seeds must be distinct seeds, at least one, got {ecfg['judge_seeds']!r}")
    return seeds


def train_judges(
    windows: Mapping[str, tuple[np.ndarray, dict[str, np.ndarray]]],
    mean: np.ndarray,
    std: np.ndarray,
    ecfg: Mapping,
    out_dir: Path,
    log: Callable[[str], None],
    fps: float = 60.0,
) -> Judges:
    """Train every judge, one classifier per seed of ``ecfg['judge_seeds']`` (early stop on the val split), test
    each ensemble on the test split and save them all under ``out_dir``."""
    if len(windows["train"][0]) == 0:
        raise ValueError("the train split has no windows; cannot train the style and action classifiers")
    seeds = judge_seeds(ecfg)
    out: dict[str, Ensemble] = {}
    accuracy: dict[str, dict] = {}
    for name, (label, channels) in JUDGES.items():
        (train_w, train_y), (val_w, val_y), (test_w, test_y) = (
            judge_labels(label, *windows[split], fps) for split in ("train", "val", "test"))
        t0 = time.perf_counter()
        members = []
        for k, seed in enumerate(seeds):
            clf = train_classifier(
                train_w, train_y, mean, std, label=label, channels=channels,
                val_windows=val_w if len(val_w) else None, val_labels=val_y if len(val_w) else None,
                epochs=int(ecfg["classifier_epochs"]), steps_per_epoch=int(ecfg["classifier_steps_per_epoch"]),
                batch_size=int(ecfg["classifier_batch_size"]), lr=float(ecfg["classifier_lr"]),
                patience=int(ecfg["classifier_patience"]), width=int(ecfg["classifier_width"]), seed=seed,
            )  # fmt: skip
            clf.meta["fps"] = float(fps)  # the frame rate its windows were cut at (reslgan judge resamples to it)
            clf.meta["test"] = {k_: v for k_, v in clf.accuracy(test_w, test_y).items() if k_ != "per_class"}
            save_classifier(clf, out_dir / member_file(name, k))
            members.append(clf)
        judge = Ensemble(members)
        acc = judge.accuracy(test_w, test_y)
        acc.update(train_seconds=time.perf_counter() - t0, classes=list(judge.classes), seeds=seeds)
        acc["no_test_windows"] = [c for c in judge.classes if c not in acc["per_class"]]
        out[name], accuracy[name] = judge, acc
        log(f"{name} judge ({len(seeds)} seeds): {acc['accuracy']:.1%} on {acc['n']} real test windows "
            f"({acc['train_seconds']:.0f} s)")  # fmt: skip
    write_text(out_dir / INDEX_FILE, json.dumps({"seeds": seeds, "fps": float(fps), "accuracy": accuracy}, indent=1))
    return Judges(out["style"], out["style_pose"], out["action"], accuracy, seeds, float(fps))


def judge_labels(label: str, windows: np.ndarray, columns: Mapping[str, np.ndarray], fps: float,
                 ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """The windows (N', W, 66) a judge of ``label`` learns or is tested on, with their labels (N',): the style
    column as it is; actions as each window shows them (``actions.window_actions``), windows not scored left out."""
    if label != "action":
        return windows, np.asarray(columns[label]).astype(str) if len(windows) else np.zeros(0, str)
    if len(windows) == 0:
        return windows, np.zeros(0, str)
    labels = window_actions(columns["action"], windows, fps)
    scored = labels != ""
    return windows[scored], labels[scored]


def load_judges(folder: Path) -> Judges:
    """The judges ``train_judges`` saved in ``folder``; ValueError naming the folder if they are not there."""
    folder = Path(folder)
    index = folder / INDEX_FILE
    if not index.is_file():
        raise ValueError(f"{folder}: no trained judges here (no {INDEX_FILE}); run the judges rule or train_judges")
    meta = json.loads(index.read_text())
    seeds = [int(s) for s in meta["seeds"]]
    judges = {name: Ensemble([load_classifier(folder / member_file(name, k)) for k in range(len(seeds))])
              for name in JUDGES}  # fmt: skip
    return Judges(judges["style"], judges["style_pose"], judges["action"], meta["accuracy"], seeds,
                  float(meta["fps"]))  # fmt: skip


def log_stderr(msg: str) -> None:
    """A progress line on stderr, ``[reslgan]`` first (a workflow job's log)."""
    print(f"[reslgan] {msg}", file=sys.stderr, flush=True)


def train_judge_files(index_path: Path, stats_path: Path, out_dir: Path, cfg: Mapping | None, fps: float,
                      threads: int | None = 1, log: Callable[[str], None] | None = None) -> Path:  # fmt: skip
    """The workflow's judges stage: the windows of every split of the shards, judges trained into ``out_dir``.
    ``cfg``: the ``evaluate`` config section (its ``classifier_*`` and ``judge_seeds`` keys are used);
    ``threads``: torch CPU threads (None keeps torch's setting)."""
    ecfg = config.merge(config.preset_file("evaluate"), dict(cfg or {}), "evaluate", "evaluate config")
    windows = {split: load_windows(Path(index_path), split) for split in SPLITS}
    mean, std = load_stats(Path(stats_path))
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    with torch_threads(threads):
        train_judges(windows, mean, std, ecfg, Path(out_dir), log or log_stderr, fps)
    return Path(out_dir)
