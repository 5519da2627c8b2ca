"""Style and action classifiers trained on real windows: the judges behind SRA, CRA and FMD.

A stylised clip "has" a style only if a classifier trained on real motion of that style says so
(style recognition accuracy, SRA) while another still recognises its action (content recognition
accuracy, CRA); the Fréchet motion distance (FMD) compares the classifier's penultimate features of
generated and real windows. Both judges are the same small 1-D convolutional net over normalised
features with mean+max temporal pooling, so they take windows or whole clips of any length. Training
is on CPU, class-balanced and seeded; the best epoch on the validation split is kept.

``channels="pose"`` makes a judge that sees only the 63 local-pose values (the root velocities are
held at their mean): real tired and old walks are slower than neutral ones, so a judge that sees the
speed could call a slowed-down walk "old" whatever its pose. SRA is reported by both judges.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch import nn

from reslgan.common.atomic import atomic_output
from reslgan.data.features import N_FEATURES, ROOT
from reslgan.data.windows import window_starts

CHANNELS = ("all", "pose")


class MotionClassifier(nn.Module):
    """Conv1d ×3 (the last two with stride 2) → mean ‖ max over time → 128-d embedding → class logits.

    The input is raw features (B, T, 66); the train-split mean and std are buffers, so a saved model
    normalises by itself.
    """

    def __init__(
        self, n_classes: int, width: int = 64, embed_dim: int = 128, dropout: float = 0.2, channels: str = "all"
    ) -> None:
        super().__init__()
        if n_classes < 1:
            raise ValueError(f"a classifier needs at least one class, got {n_classes}")
        if channels not in CHANNELS:
            raise ValueError(f"classifier channels must be one of {', '.join(CHANNELS)}, got {channels!r}")
        self.channels = channels
        self.register_buffer("mean", torch.zeros(N_FEATURES))
        self.register_buffer("std", torch.ones(N_FEATURES))
        mask = torch.ones(N_FEATURES)
        if channels == "pose":
            mask[ROOT] = 0.0
        self.register_buffer("mask", mask, persistent=False)
        self.convs = nn.Sequential(
            nn.Conv1d(N_FEATURES, width, 5, padding=2),
            nn.LeakyReLU(0.2),
            nn.Conv1d(width, width * 3 // 2, 5, stride=2, padding=2),
            nn.LeakyReLU(0.2),
            nn.Conv1d(width * 3 // 2, width * 2, 5, stride=2, padding=2),
            nn.LeakyReLU(0.2),
        )
        self.embed_layer = nn.Sequential(nn.Linear(width * 4, embed_dim), nn.LeakyReLU(0.2))
        self.head = nn.Sequential(nn.Dropout(dropout), nn.Linear(embed_dim, n_classes))

    def embed(self, x: torch.Tensor) -> torch.Tensor:
        """Penultimate features (B, embed_dim) of raw feature windows (B, T, 66)."""
        if x.dim() != 3 or x.shape[-1] != N_FEATURES:
            raise ValueError(f"classifier input must be (B, T, {N_FEATURES}), got {tuple(x.shape)}")
        h = self.convs(((x - self.mean) / self.std * self.mask).transpose(1, 2))
        return self.embed_layer(torch.cat([h.mean(dim=-1), h.amax(dim=-1)], dim=-1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.embed(x))


@dataclass
class Classifier:
    """A trained classifier with its class names and what it was trained and tested on."""

    model: MotionClassifier
    classes: list[str]
    label: str
    window: int
    meta: dict = field(default_factory=dict)

    @torch.no_grad()
    def logits(self, windows: np.ndarray, batch_size: int = 256) -> np.ndarray:
        """Class logits (N, C) of windows (N, T, 66) (one T for the whole batch)."""
        self.model.eval()
        windows = np.asarray(windows, dtype=np.float32)
        out = [self.model(torch.from_numpy(windows[i : i + batch_size])) for i in range(0, len(windows), batch_size)]
        return torch.cat(out).numpy() if out else np.zeros((0, len(self.classes)), np.float32)

    @torch.no_grad()
    def embed(self, windows: np.ndarray, batch_size: int = 256) -> np.ndarray:
        """Penultimate features (N, D) of windows (N, T, 66), the space FMD is measured in."""
        self.model.eval()
        windows = np.asarray(windows, dtype=np.float32)
        out = [
            self.model.embed(torch.from_numpy(windows[i : i + batch_size])) for i in range(0, len(windows), batch_size)
        ]
        return torch.cat(out).numpy() if out else np.zeros((0, self.model.embed_layer[0].out_features), np.float32)

    def predict(self, windows: np.ndarray) -> np.ndarray:
        """Predicted class names (N,) of windows (N, T, 66)."""
        logits = self.logits(windows)
        return np.array(self.classes, dtype=object)[logits.argmax(axis=1)] if len(logits) else np.zeros(0, object)

    def clip_windows(self, features: np.ndarray) -> np.ndarray:
        """A whole clip (T, 66) cut into classifier windows (half-overlapping; the clip itself if shorter)."""
        features = np.asarray(features, dtype=np.float32)
        starts = window_starts(features.shape[0], self.window, max(1, self.window // 2), whole_if_short=True)
        width = min(self.window, features.shape[0])
        return features[starts[:, None] + np.arange(width)[None]]

    def predict_clip(self, features: np.ndarray) -> tuple[str, np.ndarray]:
        """The class of a whole clip (T, 66): mean softmax over its windows; returns (name, probabilities)."""
        logits = self.logits(self.clip_windows(features))
        probs = torch.softmax(torch.from_numpy(logits), dim=1).mean(dim=0).numpy()
        return self.classes[int(probs.argmax())], probs

    def accuracy(self, windows: np.ndarray, labels: Sequence[str]) -> dict:
        """Window accuracy, balanced (mean per-class) accuracy and per-class accuracy with counts."""
        return window_accuracy(self.predict(windows) if len(labels) else np.zeros(0, object), labels, self.classes)


def window_accuracy(pred: np.ndarray, labels: Sequence[str], classes: Sequence[str]) -> dict:
    """Accuracy figures of predicted class names ``pred`` (N,) against ``labels`` (N,): window accuracy,
    balanced (mean per-class over the known ``classes``) accuracy and per-class accuracy with counts."""
    labels = np.asarray(labels, dtype=object)
    if len(labels) == 0:
        return {"n": 0, "accuracy": float("nan"), "balanced_accuracy": float("nan"), "per_class": {}}
    per_class = {}
    for c in sorted(set(labels)):
        m = labels == c
        per_class[str(c)] = {"n": int(m.sum()), "accuracy": float(np.mean(pred[m] == c))}
    known = [v["accuracy"] for c, v in per_class.items() if c in classes]
    return {
        "n": int(len(labels)),
        "accuracy": float(np.mean(pred == labels)),
        "balanced_accuracy": float(np.mean(known)) if known else float("nan"),
        "per_class": per_class,
    }


@dataclass
class Ensemble:
    """Classifiers of one kind (same label, classes and window) trained with different seeds, judging together:
    the class of a window or clip is the argmax of their mean probabilities.

    Why: one small net's verdict on generated motion depends on its training seed (on the shared data, one
    seed's style judge called a model's old walks old 11 % of the time, the other two 89 %), so SRA measured
    by one judge mixes the model's variance with the judge's. FMD is measured in the first member's embedding
    space (one space, comparable with a single judge's).
    """

    members: list[Classifier]

    def __post_init__(self) -> None:
        if not self.members:
            raise ValueError("an ensemble of judges needs at least one classifier")
        first = self.members[0]
        for m in self.members[1:]:
            if (m.classes, m.label, m.window) != (first.classes, first.label, first.window):
                raise ValueError(f"ensemble members differ: {m.label} {m.classes} window {m.window} vs "
                                 f"{first.label} {first.classes} window {first.window}")  # fmt: skip

    @property
    def classes(self) -> list[str]:
        return self.members[0].classes

    @property
    def label(self) -> str:
        return self.members[0].label

    def probabilities(self, windows: np.ndarray) -> np.ndarray:
        """Mean class probabilities (N, C) of windows (N, T, 66) over the members."""
        probs = [torch.softmax(torch.from_numpy(m.logits(windows)), dim=1).numpy() for m in self.members]
        return np.mean(probs, axis=0)

    def predict(self, windows: np.ndarray) -> np.ndarray:
        probs = self.probabilities(windows)
        return np.array(self.classes, dtype=object)[probs.argmax(axis=1)] if len(probs) else np.zeros(0, object)

    def embed(self, windows: np.ndarray) -> np.ndarray:
        """The first member's penultimate features: the space FMD is measured in."""
        return self.members[0].embed(windows)

    def clip_windows(self, features: np.ndarray) -> np.ndarray:
        return self.members[0].clip_windows(features)

    def predict_clip(self, features: np.ndarray) -> tuple[str, np.ndarray]:
        """The class of a whole clip (T, 66): the mean over members of each one's mean softmax over the windows."""
        probs = np.mean([m.predict_clip(features)[1] for m in self.members], axis=0)
        return self.classes[int(probs.argmax())], probs

    def accuracy(self, windows: np.ndarray, labels: Sequence[str]) -> dict:
        return window_accuracy(self.predict(windows) if len(labels) else np.zeros(0, object), labels, self.classes)


def _balanced_accuracy(pred: np.ndarray, target: np.ndarray) -> float:
    present = np.unique(target)
    return float(np.mean([np.mean(pred[target == c] == c) for c in present]))


def train_classifier(
    windows: np.ndarray,
    labels: Sequence[str],
    mean: np.ndarray,
    std: np.ndarray,
    *,
    label: str = "style",
    val_windows: np.ndarray | None = None,
    val_labels: Sequence[str] | None = None,
    epochs: int = 15,
    steps_per_epoch: int = 150,
    batch_size: int = 64,
    lr: float = 1e-3,
    patience: int = 4,
    width: int = 64,
    noise: float = 0.05,
    seed: int = 0,
    channels: str = "all",
) -> Classifier:
    """Train on windows (N, W, 66) with string labels; early-stops on balanced validation accuracy.

    Keeps the epoch with the best (balanced val accuracy, then lower val loss); stops after ``patience``
    epochs without a better accuracy, or after a second epoch at 100 %.

    Batches draw every class equally often (rare styles are not drowned by walks in "neutral"), each
    batch is a random crop of W/2..W frames (whole clips of other lengths are classified too) plus a
    little Gaussian noise in normalised units. Without a validation set 15 % of the training windows
    (stratified) are held out. Deterministic for a given seed on CPU.
    """
    windows = np.asarray(windows, dtype=np.float32)
    labels = np.asarray(labels, dtype=object).astype(str)
    if windows.ndim != 3 or windows.shape[-1] != N_FEATURES or len(windows) != len(labels) or len(windows) == 0:
        raise ValueError(f"need windows (N, W, {N_FEATURES}) with N labels, got {windows.shape} and {len(labels)}")
    rng = np.random.default_rng(seed)
    torch.manual_seed(seed)
    classes = sorted(set(labels.tolist()))
    y = np.array([classes.index(c) for c in labels], dtype=np.int64)
    if val_windows is None or val_labels is None or len(val_labels) == 0:
        val_mask = np.zeros(len(y), bool)
        for c in range(len(classes)):
            where = np.flatnonzero(y == c)
            if len(where) >= 4:
                val_mask[rng.choice(where, max(1, int(round(0.15 * len(where)))), replace=False)] = True
        val_x, val_y = windows[val_mask], y[val_mask]
        windows, y = windows[~val_mask], y[~val_mask]
        val_source = "held-out 15% of train"
    else:
        vl = np.asarray(val_labels, dtype=object).astype(str)
        keep = np.isin(vl, classes)
        val_x = np.asarray(val_windows, dtype=np.float32)[keep]
        val_y = np.array([classes.index(c) for c in vl[keep]], dtype=np.int64)
        val_source = "val split"

    model = MotionClassifier(len(classes), width=width, channels=channels)
    model.mean.copy_(torch.as_tensor(np.asarray(mean, dtype=np.float32)))
    model.std.copy_(torch.as_tensor(np.maximum(np.asarray(std, dtype=np.float32), 1e-3)))
    clf = Classifier(model, classes, label, int(windows.shape[1]))
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    loss_fn = nn.CrossEntropyLoss()
    by_class = [np.flatnonzero(y == c) for c in range(len(classes))]
    present = [c for c in range(len(classes)) if len(by_class[c])]
    w = windows.shape[1]
    std_t = model.std.clone()
    best, best_state, best_epoch, bad, best_acc = (-1.0, 0.0), None, 0, 0, -1.0
    history = []
    for epoch in range(epochs):
        model.train()
        total = 0.0
        for _ in range(steps_per_epoch):
            cls = rng.choice(present, batch_size)
            idx = np.array([by_class[c][rng.integers(len(by_class[c]))] for c in cls])
            crop = int(rng.integers(max(8, w // 2), w + 1)) if w > 16 else w
            off = rng.integers(0, w - crop + 1, batch_size)
            xb = torch.from_numpy(windows[idx[:, None], off[:, None] + np.arange(crop)[None]])
            if noise > 0:
                xb = xb + torch.randn(xb.shape, generator=None) * noise * std_t
            loss = loss_fn(model(xb), torch.from_numpy(cls.astype(np.int64)))
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += float(loss.detach())
        ex, ey = (val_x, val_y) if len(val_y) else (windows, y)
        logits = clf.logits(ex)
        acc = _balanced_accuracy(logits.argmax(axis=1), ey)
        val_loss = float(loss_fn(torch.from_numpy(logits), torch.from_numpy(ey)))
        history.append({"epoch": epoch, "loss": total / steps_per_epoch, "val_balanced_accuracy": acc,
                        "val_loss": val_loss})  # fmt: skip
        score = (acc, -val_loss)  # ties in accuracy (common on small sets) go to the more confident model
        if score > best:
            best, best_epoch = score, epoch
            best_state = {k: v.detach().clone() for k, v in model.state_dict().items()}
        # Patience counts epochs without a better accuracy (a falling loss alone does not keep training).
        bad = 0 if acc > best_acc else bad + 1
        best_acc = max(best_acc, acc)
        if bad >= patience or (acc >= 1.0 and bad >= 1):  # a second perfect epoch: nothing left to gain
            break
    assert best_state is not None
    model.load_state_dict(best_state)
    model.eval()
    clf.meta = {
        "label": label, "classes": classes, "window": int(w), "width": int(width), "channels": channels,
        "seed": int(seed),
        "n_train": int(len(y)), "n_val": int(len(val_y)), "val_source": val_source,
        "best_epoch": int(best_epoch), "val_balanced_accuracy": float(best[0]), "history": history,
    }  # fmt: skip
    return clf


def save_classifier(clf: Classifier, path: Path) -> None:
    """``torch.save`` of the state dict plus plain metadata (loadable with ``weights_only=True``)."""
    meta = {k: v for k, v in clf.meta.items()}
    meta.update(label=clf.label, classes=list(clf.classes), window=int(clf.window))
    meta.setdefault("width", int(clf.model.convs[0].out_channels))
    with atomic_output(path) as tmp:
        torch.save({"state_dict": clf.model.state_dict(), "meta": meta}, tmp)


def load_classifier(path: Path) -> Classifier:
    """Inverse of ``save_classifier``."""
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # name the file whatever torch raised
        raise ValueError(f"{path}: not a saved classifier ({exc})") from exc
    meta = blob["meta"]
    model = MotionClassifier(len(meta["classes"]), width=int(meta["width"]), channels=str(meta.get("channels", "all")))
    model.load_state_dict(blob["state_dict"])
    model.eval()
    return Classifier(model, list(meta["classes"]), str(meta["label"]), int(meta["window"]), dict(meta))
