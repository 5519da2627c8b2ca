"""The judges of an evaluation: style, pose-only style and action classifiers trained on real windows.

Trained on the train split (early stop on the val split), tested on real test windows, saved beside the
results. ``style_pose`` sees no root velocities, so an output that only changed its speed cannot pass
for a style (see ``reslgan.evaluate.classifiers``).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from reslgan.evaluate.classifiers import Classifier, save_classifier, train_classifier

#: name -> (label column, input channels)
JUDGES = {"style": ("style", "all"), "style_pose": ("style", "pose"), "action": ("action", "all")}


@dataclass
class Judges:
    """The three classifiers with their real test accuracies (name -> accuracy dict)."""

    style: Classifier
    style_pose: Classifier
    action: Classifier
    accuracy: dict[str, dict]


def train_judges(
    windows: Mapping[str, tuple[np.ndarray, dict[str, np.ndarray]]],
    mean: np.ndarray,
    std: np.ndarray,
    ecfg: Mapping,
    seed: int,
    out_dir: Path,
    log: Callable[[str], None],
    fps: float = 60.0,
) -> Judges:
    """Train every judge (early stop on the val split), test it on the test split, save it under ``classifiers/``."""
    train_w, train_cols = windows["train"]
    val_w, val_cols = windows["val"]
    test_w, test_cols = windows["test"]
    if len(train_w) == 0:
        raise ValueError("the train split has no windows; cannot train the style and action classifiers")
    out: dict[str, Classifier] = {}
    accuracy: dict[str, dict] = {}
    for name, (label, channels) in JUDGES.items():
        t0 = time.perf_counter()
        clf = train_classifier(
            train_w, train_cols[label], mean, std, label=label, channels=channels,
            val_windows=val_w if len(val_w) else None, val_labels=val_cols[label] if len(val_w) else None,
            epochs=int(ecfg["classifier_epochs"]), steps_per_epoch=int(ecfg["classifier_steps_per_epoch"]),
            batch_size=int(ecfg["classifier_batch_size"]), lr=float(ecfg["classifier_lr"]),
            patience=int(ecfg["classifier_patience"]), width=int(ecfg["classifier_width"]), seed=seed,
        )  # fmt: skip
        acc = clf.accuracy(test_w, test_cols[label] if len(test_w) else [])
        acc.update(train_seconds=time.perf_counter() - t0, classes=list(clf.classes))
        acc["no_test_windows"] = [c for c in clf.classes if c not in acc["per_class"]]
        clf.meta["test"] = {k: v for k, v in acc.items() if k != "per_class"}
        clf.meta["fps"] = float(fps)  # the frame rate its windows were cut at (reslgan judge resamples to it)
        save_classifier(clf, out_dir / "classifiers" / f"{name}.pt")
        out[name], accuracy[name] = clf, acc
        log(f"{name} classifier: {acc['accuracy']:.1%} on {acc['n']} real test windows ({acc['train_seconds']:.0f} s)")
    return Judges(out["style"], out["style_pose"], out["action"], accuracy)
