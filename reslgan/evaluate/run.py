"""The evaluation stage: stylise the test split's neutral clips with every method and measure them.

Methods: ``reslgan`` (the full model), its ablations ``no_recon`` and ``no_refine``, ``identity``
(output = input: the floor of the content errors) and ``gram`` (Gram-matrix optimisation toward the
style's real train windows, the classic baseline). Every method gets the same whole clips and the
same target styles (``gram`` only the first ``gram_max_clips`` clips: it is an optimisation per clip).
Real clips of every style are measured too (method ``real``) so skating, spectra and FMD have a
reference. Outputs in ``out_dir``:

* ``metrics.parquet``: one row per method × style × clip (``ROW_COLUMNS``);
* ``summary.md`` / ``summary.csv``: classifier accuracies, means per method × style and per method,
  FMD, SRA, CRA, timing and the export check;
* ``classifiers/style.pt``, ``classifiers/action.pt``: the judges, trained on real train windows;
* ``samples/<method>/<style>/<clip>.bvh`` (+ ``.gif`` side by side with the input), ``samples/input/``;
* ``figures/*.png`` (Figs. 5-7 of the paper, metric bars, training curves) and ``report.html``.

A stylised output is measured as the user would get it from ``reslgan stylize``: the network's features
(``stylize.stylize_features``), decoded from the input's start (raw positions), exported through IK to
the canonical skeleton and back through FK (the BVH's positions; skating is measured on these).
``DEFAULTS`` lists every configuration key.
"""

from __future__ import annotations

import copy
import math
import platform
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import torch
from tqdm import tqdm

from reslgan import bvh
from reslgan import features as feat
from reslgan.atomic import atomic_output, write_text
from reslgan.clips import Clip, load_clips
from reslgan.evaluate import figures, metrics
from reslgan.evaluate.classifiers import Classifier, save_classifier, train_classifier
from reslgan.evaluate.report import EvaluationSummary, csv_text, summary_markdown, write_report
from reslgan.kinematics import motion_positions, positions_to_motion
from reslgan.models import TrainedModel, TrainedRefine, load_refine, load_trained
from reslgan.shards import SPLITS, load_index, load_stats, load_windows

#: Method name of each trained variant.
VARIANT_METHODS = {"full": "reslgan", "no_recon": "no_recon", "no_refine": "no_refine"}
ALL_METHODS = ("reslgan", "no_recon", "no_refine", "identity", "gram")

#: Every key of the ``evaluate`` config section, with its default.
DEFAULTS: dict = {
    "methods": list(ALL_METHODS),  # which methods to run (a trained variant missing from `models` is skipped)
    "neutral_style": None,  # the input style (default: the full model's neutral style)
    "styles": None,  # target styles (default: every style the full model knows, neutral excluded)
    "max_clips": None,  # cap on the test neutral clips (None: all)
    "traj_window_s": 4.0,  # window of the root-trajectory error (s)
    "skating_height_m": 0.05,  # contact: toe below floor + this in two consecutive frames
    "skating_speed_mps": 0.5,  # skating: in contact and faster than this horizontally
    "spectrum_max_hz": 10.0,  # frequency grid of the spectral distance, 0..max_hz
    "spectrum_bins": 81,
    "key_joints": {},  # style -> joint names (and optional "default"); else metrics.KEY_JOINTS
    "max_exemplars": 64,  # real train windows per style used as exemplars (spectra, Gram targets)
    "gram_iterations": 200,  # Adam iterations of the Gram baseline per clip and style (baselines' default: 300)
    "gram_lr": 0.03,
    "gram_content_weight": 1.0,
    "gram_style_weight": 1.0,
    "gram_max_clips": 5,  # the Gram baseline (the slow one) runs on the first N input clips only
    "classifier_epochs": 15,  # the style and action classifiers: at most this many epochs ...
    "classifier_steps_per_epoch": 100,  # ... of this many class-balanced batches
    "classifier_batch_size": 64,
    "classifier_lr": 1e-3,
    "classifier_patience": 3,  # early stop after this many epochs without a better val accuracy
    "classifier_width": 64,
    "min_style_accuracy": 0.8,  # below this (on real test windows) the summary and report warn that SRA means little
    "fmd_max_windows": 1024,  # cap on real reference windows per style for FMD
    "sample_clips": 1,  # input clips per method x style written as BVH under samples/
    "sample_gif_methods": ["reslgan", "no_recon", "no_refine", "gram"],  # which of those get a side-by-side GIF
    "sample_gif_styles": 3,  # GIFs for the first N target styles only (a GIF takes ~1 s and ~0.5-1 MB)
    "gif_seconds": 6.0,
    "gif_fps": 10.0,
    "gif_dpi": 60,
    "report_max_gifs": 8,  # GIFs embedded in report.html (all of them are in samples/)
    "figure_clip": 0,  # which input clip Fig. 5 shows
    "device": "auto",  # auto: RESLGAN_DEVICE, else CUDA when present, else CPU (gram always runs on the CPU)
    # torch CPU threads during the evaluation (null: leave torch's default). 1 because these small nets gain
    # little from more and lose a lot on shared cores: 40 classifier steps on 240-frame windows took 4.1 s with
    # 1 thread and 24.7 s with 2 on a busy 2-core machine.
    "torch_threads": 1,
    "training_logs": {},  # name -> CSV; default: <model stem>.log.csv (or .csv) beside each model file
}

CONTENT_COLUMNS = ("traj_err_m", "turn_vel_err", "fwd_vel_err", "side_vel_err", "joint_vel_err")
ROW_COLUMNS = (
    "method", "style", "clip", "action", "frames", *CONTENT_COLUMNS, "raw_bone_err_max", "raw_bone_err_mean",
    "export_bone_err_max", "export_dev_max_m", "skating_ratio", "slide_speed_mps", "pred_style", "style_correct",
    "pred_action", "action_correct", "gram_dist", "spectral_dist", "ms", "fps", "error",
)  # fmt: skip
_TEXT_COLUMNS = ("method", "style", "clip", "action", "pred_style", "pred_action", "error")
MEAN_COLUMNS = tuple(c for c in ROW_COLUMNS if c not in (*_TEXT_COLUMNS, "frames", "style_correct", "action_correct"))
SUMMARY_COLUMNS = ("method", "style", "n", "SRA", "CRA", "FMD", *MEAN_COLUMNS)


def resolve_config(cfg: Mapping | None) -> tuple[dict, list[str]]:
    """``DEFAULTS`` overridden by ``cfg`` (the ``evaluate`` section); unknown keys are reported, not used."""
    cfg = dict(cfg or {})
    if isinstance(cfg.get("evaluate"), Mapping):
        cfg = dict(cfg["evaluate"])  # the whole workflow config was passed
    out = copy.deepcopy(DEFAULTS)
    unknown = sorted(k for k in cfg if k not in DEFAULTS)
    for key, value in cfg.items():
        if key in DEFAULTS and value is not None:
            out[key] = copy.deepcopy(value)
    notes = [f"unknown evaluate config key(s) ignored: {', '.join(unknown)}"] if unknown else []
    bad = [m for m in out["methods"] if m not in ALL_METHODS]
    if bad:
        raise ValueError(f"evaluate.methods: unknown method(s) {bad}; choose from {', '.join(ALL_METHODS)}")
    return out, notes


# ------------------------------------------------------------------------------------------------ the judges


@dataclass
class Judges:
    """Style and action classifiers trained on real train windows, with their real test accuracies."""

    style: Classifier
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
) -> Judges:
    """Train both classifiers (early stop on the val split), test them on the test split, save them."""
    train_w, train_cols = windows["train"]
    val_w, val_cols = windows["val"]
    test_w, test_cols = windows["test"]
    if len(train_w) == 0:
        raise ValueError("the train split has no windows; cannot train the style and action classifiers")
    out: dict[str, Classifier] = {}
    accuracy: dict[str, dict] = {}
    for label in ("style", "action"):
        t0 = time.perf_counter()
        clf = train_classifier(
            train_w, train_cols[label], mean, std, label=label,
            val_windows=val_w if len(val_w) else None, val_labels=val_cols[label] if len(val_w) else None,
            epochs=int(ecfg["classifier_epochs"]), steps_per_epoch=int(ecfg["classifier_steps_per_epoch"]),
            batch_size=int(ecfg["classifier_batch_size"]), lr=float(ecfg["classifier_lr"]),
            patience=int(ecfg["classifier_patience"]), width=int(ecfg["classifier_width"]), seed=seed,
        )  # fmt: skip
        acc = clf.accuracy(test_w, test_cols[label] if len(test_w) else [])
        acc.update(train_seconds=time.perf_counter() - t0, classes=list(clf.classes))
        acc["no_test_windows"] = [c for c in clf.classes if c not in acc["per_class"]]
        clf.meta["test"] = {k: v for k, v in acc.items() if k != "per_class"}
        save_classifier(clf, out_dir / "classifiers" / f"{label}.pt")
        out[label], accuracy[label] = clf, acc
        log(f"{label} classifier: {acc['accuracy']:.1%} on {acc['n']} real test windows ({acc['train_seconds']:.0f} s)")
    return Judges(out["style"], out["action"], accuracy)


class GramJudge:
    """``baselines.gram_style_distance`` with each style's mean Gram matrices computed once, not per output.

    Same formula: per refine-encoder level ``|G_out - mean G_exemplars|_F / |mean G_exemplars|_F``, averaged.
    """

    def __init__(self, trained_refine: TrainedRefine) -> None:
        self.refine = trained_refine
        self.targets: dict[str, list[torch.Tensor]] = {}

    def add_style(self, style: str, exemplars: Sequence[np.ndarray]) -> None:
        from reslgan import baselines

        r = self.refine
        self.targets[style] = baselines.style_grams(r.refine, r.mean, r.std, list(exemplars))

    @torch.no_grad()
    def distance(self, features: np.ndarray, style: str) -> float:
        from reslgan import baselines

        r = self.refine
        x = torch.as_tensor((np.asarray(features, np.float32) - r.mean) / r.std)[None]
        grams = [g[0] for g in baselines.gram_matrix(r.refine.encode(x))]
        pairs = zip(grams, self.targets[style], strict=True)
        return float(
            torch.stack([torch.linalg.norm(g - t) / torch.linalg.norm(t).clamp_min(1e-12) for g, t in pairs]).mean()
        )


# ------------------------------------------------------------------------------------------------ measuring


@dataclass
class StyleReference:
    """What an output of one target style is compared with: real train windows of that style."""

    exemplars: np.ndarray  # (N, W, 66) real train windows (subsampled to max_exemplars)
    spectrum: np.ndarray  # (bins, key joints) mean key-joint spectrum of the exemplars
    key_joints: tuple[int, ...]
    fmd_features: np.ndarray  # style-classifier embeddings of (up to fmd_max_windows) train windows


class Measurer:
    """Computes one metrics row per output and collects what FMD and the figures need."""

    def __init__(self, judges: Judges, refs: Mapping[str, StyleReference], gram: GramJudge, fps: float, ecfg: Mapping):
        self.judges, self.refs, self.gram, self.fps = judges, refs, gram, fps
        self.window_s = float(ecfg["traj_window_s"])
        self.skating = (float(ecfg["skating_height_m"]), float(ecfg["skating_speed_mps"]))
        self.spectrum_args = (float(ecfg["spectrum_max_hz"]), int(ecfg["spectrum_bins"]))
        self.embeddings: dict[tuple[str, str], list[np.ndarray]] = {}
        self.spectra: dict[tuple[str, str], list[np.ndarray]] = {}

    def __call__(self, method: str, style: str, clip: Clip, out: np.ndarray, reference: np.ndarray | None) -> dict:
        """The row of ``out`` (T, 66), an output of ``clip`` in ``style``; content errors against ``reference``."""
        row: dict = {c: math.nan for c in ROW_COLUMNS}
        row.update(method=method, style=style, clip=clip.name, action=clip.action, frames=int(out.shape[0]), error="",
                   pred_style="", pred_action="")  # fmt: skip
        if not np.all(np.isfinite(out)):
            row["error"] = "non-finite output"
            return row
        if reference is not None:
            row.update(metrics.content_errors(reference, out, self.fps, self.window_s))
        raw = feat.decode(out, self.fps, clip.start)
        exported = motion_positions(positions_to_motion(raw, self.fps))
        row["raw_bone_err_max"], row["raw_bone_err_mean"] = metrics.bone_length_error(raw)
        row["export_bone_err_max"] = metrics.bone_length_error(exported)[0]
        row["export_dev_max_m"] = float(np.abs(exported - raw).max())
        row["skating_ratio"], row["slide_speed_mps"] = metrics.skating(exported, self.fps, *self.skating)
        row["pred_style"] = self.judges.style.predict_clip(out)[0]
        row["style_correct"] = float(row["pred_style"] == style)
        row["pred_action"] = self.judges.action.predict_clip(out)[0]
        row["action_correct"] = float(row["pred_action"] == clip.action)
        ref = self.refs.get(style)
        if ref is not None:
            spec = metrics.joint_spectrum(out, self.fps, ref.key_joints, *self.spectrum_args)
            row["spectral_dist"] = metrics.spectral_distance(spec, ref.spectrum)
            row["gram_dist"] = self.gram.distance(out, style)
            self.spectra.setdefault((method, style), []).append(spec)
        style_clf = self.judges.style
        self.embeddings.setdefault((method, style), []).append(style_clf.embed(style_clf.clip_windows(out)))
        return row

    def fmd(self) -> dict[tuple[str, str], float]:
        """Fréchet distance per (method, style) between output windows' and real train windows' embeddings."""
        return {
            key: metrics.frechet_distance(np.concatenate(chunks), self.refs[key[1]].fmd_features)
            for key, chunks in self.embeddings.items()
            if key[1] in self.refs
        }


def style_references(
    styles: Sequence[str],
    train: tuple[np.ndarray, dict[str, np.ndarray]],
    judges: Judges,
    fps: float,
    ecfg: Mapping,
    rng: np.random.Generator,
) -> tuple[dict[str, StyleReference], list[str]]:
    """Exemplars, mean spectra and FMD reference features of each style (styles without train windows: none)."""
    windows, cols = train
    refs, notes = {}, []
    for style in styles:
        where = np.flatnonzero(cols["style"] == style)
        if len(where) == 0:
            notes.append(f"style {style!r} has no real train windows: its spectral and Gram distances and FMD are n/a")
            continue
        joints = metrics.key_joints(style, ecfg["key_joints"] or None)
        ex = windows[where[_subsample(len(where), int(ecfg["max_exemplars"]), rng)]].astype(np.float64)
        spectrum = metrics.mean_spectrum(
            list(ex), fps, joints, float(ecfg["spectrum_max_hz"]), int(ecfg["spectrum_bins"])
        )
        fmd_windows = windows[where[_subsample(len(where), int(ecfg["fmd_max_windows"]), rng)]]
        refs[style] = StyleReference(ex, spectrum, joints, judges.style.embed(fmd_windows))
    return refs, notes


# ------------------------------------------------------------------------------------------------ helpers


@dataclass
class _Inputs:
    clips: list[Clip]
    split: str
    notes: list[str] = field(default_factory=list)


def _clip_names(index: Mapping[str, np.ndarray], split: str, style: str) -> list[str]:
    return sorted(set(index["clip"][(index["split"] == split) & (index["style"] == style)].tolist()))


def select_inputs(
    index: Mapping[str, np.ndarray], stores: Sequence[Path], neutral: str, max_clips: int | None
) -> _Inputs:
    """Whole neutral clips of the test split (the val split's when the test split has none), by name."""
    notes = []
    names, split = _clip_names(index, "test", neutral), "test"
    if not names:
        names, split = _clip_names(index, "val", neutral), "val"
        notes.append(f"the test split has no {neutral!r} clips: the val split's are the inputs")
    if not names:
        raise ValueError(f"no {neutral!r} clips in the test or val split of the index; nothing to stylise")
    if max_clips is not None and len(names) > int(max_clips):
        notes.append(f"inputs capped at {int(max_clips)} of {len(names)} {split} {neutral!r} clips (max_clips)")
        names = names[: int(max_clips)]
    clips = sorted(load_clips(stores, set(names)), key=lambda c: c.name)
    missing = sorted(set(names) - {c.name for c in clips})
    if missing:
        raise ValueError(
            f"clip(s) {missing[:5]} of the index are in none of the clip stores {[str(p) for p in stores]}"
        )
    return _Inputs(clips, split, notes)


def real_clips(
    index: Mapping[str, np.ndarray], stores: Sequence[Path], styles: Sequence[str]
) -> dict[str, tuple[str, list[Clip]]]:
    """Per style its real clips of the test split (else val, else train), with the split used."""
    wanted: dict[str, tuple[str, list[str]]] = {}
    for style in styles:
        for split in ("test", "val", "train"):
            names = _clip_names(index, split, style)
            if names:
                wanted[style] = (split, names)
                break
    names = {n for _, ns in wanted.values() for n in ns}
    by_name = {c.name: c for c in load_clips(stores, names)} if names else {}
    return {s: (split, [by_name[n] for n in ns if n in by_name]) for s, (split, ns) in wanted.items()}


def data_counts(index: Mapping[str, np.ndarray]) -> list[dict]:
    """Clips and windows per split and style (and in all), from the shard index."""
    rows = []
    for style in [*sorted(set(index["style"].tolist())), None]:
        row: dict[str, object] = {"style": style or "all"}
        for split in SPLITS:
            m = (index["split"] == split) & (True if style is None else index["style"] == style)
            row[f"{split}_clips"] = len(set(index["clip"][m].tolist()))
            row[f"{split}_windows"] = int(np.sum(m))
        rows.append(row)
    return rows


def training_logs(models: Mapping[str, Path], refine_path: Path, configured: Mapping[str, str]) -> dict[str, Path]:
    """Training log CSVs: the configured ones, else ``<stem>.log.csv`` (or ``<stem>.csv``) beside each model."""
    if configured:
        return {str(k): Path(v) for k, v in configured.items() if Path(v).is_file()}
    found = {}
    for name, path in [("refine", Path(refine_path)), *((f"gan_{v}", Path(p)) for v, p in models.items())]:
        for candidate in (path.with_name(path.stem + ".log.csv"), path.with_suffix(".csv")):
            if candidate.is_file():
                found[name] = candidate
                break
    return found


def _subsample(n: int, k: int, rng: np.random.Generator) -> np.ndarray:
    return np.arange(n) if n <= k else np.sort(rng.choice(n, k, replace=False))


def _finite(values: Sequence[float]) -> np.ndarray:
    arr = np.asarray([math.nan if v is None else v for v in values], dtype=np.float64)
    return arr[np.isfinite(arr)]


def _mean(values: Sequence[float]) -> float:
    arr = _finite(values)
    return float(arr.mean()) if arr.size else math.nan


def _max(values: Sequence[float]) -> float:
    arr = _finite(values)
    return float(arr.max()) if arr.size else math.nan


def write_metrics(rows: Sequence[Mapping], path: Path) -> None:
    """metrics.parquet atomically: text columns as strings, ``frames`` int64, everything else float64."""
    arrays = {}
    for c in ROW_COLUMNS:
        values = [r.get(c) for r in rows]
        if c in _TEXT_COLUMNS:
            arrays[c] = pa.array(["" if v is None else str(v) for v in values], type=pa.string())
        elif c == "frames":
            arrays[c] = pa.array([int(v) for v in values], type=pa.int64())
        else:
            arrays[c] = pa.array([math.nan if v is None else float(v) for v in values], type=pa.float64())
    with atomic_output(path) as tmp:
        pq.write_table(pa.table(arrays), tmp)


def summarise(
    rows: Sequence[Mapping], fmd: Mapping[tuple[str, str], float], methods: Sequence[str], styles: Sequence[str],
    neutral: str,
) -> list[dict]:  # fmt: skip
    """Means per method × style, and per method over the target styles (its FMD: the mean of the per-style FMDs)."""
    out = []
    for method in methods:
        for style in [*styles, *([neutral] if method == "real" else [])]:
            srows = [r for r in rows if r["method"] == method and r["style"] == style]
            if srows:
                out.append(_summary_row(method, style, srows, fmd.get((method, style), math.nan)))
        mrows = [r for r in rows if r["method"] == method and r["style"] in styles]
        if mrows:
            out.append(
                _summary_row(method, "all", mrows, _mean([fmd[(method, s)] for s in styles if (method, s) in fmd]))
            )
    return out


def _summary_row(method: str, style: str, rows: Sequence[Mapping], fmd: float) -> dict:
    sra, cra = _mean([r["style_correct"] for r in rows]), _mean([r["action_correct"] for r in rows])
    row = {"method": method, "style": style, "n": len(rows), "FMD": fmd, "SRA": sra, "CRA": cra}
    row.update({c: _mean([r[c] for r in rows]) for c in MEAN_COLUMNS})
    return row


# ------------------------------------------------------------------------------------------------ evaluate


def evaluate(
    index_path: Path,
    stats_path: Path,
    clip_store_paths: Sequence[Path],
    models: Mapping[str, Path],
    refine_path: Path,
    out_dir: Path,
    cfg: Mapping | None = None,
    seed: int = 0,
    *,
    full_config: Mapping | None = None,
    progress: bool = True,
) -> Path:
    """Run the whole evaluation (see the module docstring) and return ``out_dir``.

    ``models`` maps a variant (full, no_recon, no_refine) to its GAN model file; ``cfg`` is the
    ``evaluate`` config section (``DEFAULTS`` lists its keys); ``full_config`` (the whole workflow
    config) is only shown in the report.
    """
    ecfg, notes = resolve_config(cfg)
    threads = torch.get_num_threads()
    if ecfg["torch_threads"]:
        torch.set_num_threads(int(ecfg["torch_threads"]))
    try:
        return _evaluate(index_path, stats_path, clip_store_paths, models, refine_path, out_dir, ecfg, notes, seed,
                         full_config, progress)  # fmt: skip
    finally:
        torch.set_num_threads(threads)


def _evaluate(
    index_path: Path, stats_path: Path, clip_store_paths: Sequence[Path], models: Mapping[str, Path],
    refine_path: Path, out_dir: Path, ecfg: dict, notes: list[str], seed: int, full_config: Mapping | None,
    progress: bool,
) -> Path:  # fmt: skip
    from reslgan import stylize as stylize_module
    from reslgan.train import resolve_device

    t_total = time.perf_counter()
    index_path, stats_path, refine_path, out_dir = Path(index_path), Path(stats_path), Path(refine_path), Path(out_dir)
    stores = [Path(p) for p in clip_store_paths]
    out_dir.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)

    def log(msg: str) -> None:
        if progress:
            tqdm.write(f"[reslgan] {msg}", file=sys.stderr)

    # ---- models, styles, methods, inputs
    device = resolve_device(str(ecfg["device"]))
    index = load_index(index_path)
    mean, std = load_stats(stats_path)
    trained: dict[str, TrainedModel] = {}
    for variant, path in models.items():
        if variant not in VARIANT_METHODS:
            raise ValueError(f"{path}: unknown variant {variant!r} (expected one of {', '.join(VARIANT_METHODS)})")
        trained[VARIANT_METHODS[variant]] = load_trained(Path(path)).to(device)
    if not trained:
        raise ValueError("evaluate needs at least one trained model (models is empty)")
    lead = trained.get("reslgan") or next(iter(trained.values()))
    fps = float(lead.fps)
    neutral = str(ecfg["neutral_style"] or lead.neutral)
    styles = [str(s) for s in (ecfg["styles"] or lead.styles) if str(s) != neutral]
    if not styles:
        raise ValueError(f"no target style to evaluate (model styles {lead.styles}, neutral {neutral!r})")
    methods = [m for m in ecfg["methods"] if m not in VARIANT_METHODS.values() or m in trained]
    notes += [f"method {m} skipped: no trained model for it was given" for m in ecfg["methods"] if m not in methods]
    for m, model in trained.items():
        missing = [s for s in styles if s not in model.styles]
        if missing:
            notes.append(f"{m}: the model does not know style(s) {missing}; those rows are absent")
    inputs = select_inputs(index, stores, neutral, ecfg["max_clips"])
    notes += inputs.notes
    real = real_clips(index, stores, [neutral, *styles])
    for clip in [*inputs.clips, *(c for _, cs in real.values() for c in cs)]:
        if abs(clip.fps - fps) > 1e-6 * fps:
            raise ValueError(f"clip {clip.name} is at {clip.fps:g} fps but the models run at {fps:g} fps")
    log(f"evaluating {len(inputs.clips)} {inputs.split} {neutral!r} clips x {len(styles)} styles x {methods} "
        f"on {device}")  # fmt: skip

    # ---- judges and references
    windows = {split: load_windows(index_path, split) for split in SPLITS}
    judges = train_judges(windows, mean, std, ecfg, seed, out_dir, log)
    notes += [f"style {s!r} has no train windows: the style classifier cannot recognise it (its SRA is 0)"
              for s in [neutral, *styles] if s not in judges.style.classes]  # fmt: skip
    refs, ref_notes = style_references([neutral, *styles], windows["train"], judges, fps, ecfg, rng)
    notes += ref_notes
    trained_refine = load_refine(refine_path)
    trained_refine.refine.cpu().eval()
    gram = GramJudge(trained_refine)
    for style, ref in refs.items():
        gram.add_style(style, ref.exemplars)
    measure = Measurer(judges, refs, gram, fps, ecfg)

    # ---- methods
    gram_clips = {c.name for c in inputs.clips[: int(ecfg["gram_max_clips"])]}
    if "gram" in methods and len(gram_clips) < len(inputs.clips):
        notes.append(f"gram runs on the first {len(gram_clips)} of {len(inputs.clips)} input clips (gram_max_clips), "
                     f"{int(ecfg['gram_iterations'])} Adam iterations each")  # fmt: skip

    def stylize(method: str, clip: Clip, style: str, k: int) -> np.ndarray:
        if method == "identity":
            return clip.features.astype(np.float64)
        if method == "gram":
            from reslgan import baselines

            return baselines.gram_stylize(
                trained_refine, trained_refine.mean, trained_refine.std, clip.features, list(refs[style].exemplars),
                fps, iterations=int(ecfg["gram_iterations"]), lr=float(ecfg["gram_lr"]),
                content_weight=float(ecfg["gram_content_weight"]), style_weight=float(ecfg["gram_style_weight"]),
                seed=seed + k,
            )  # fmt: skip
        return stylize_module.stylize_features(trained[method], clip.features, style)

    def runnable(method: str, clip: Clip, style: str) -> bool:
        if method == "gram":
            return clip.name in gram_clips and style in refs
        return method not in trained or style in trained[method].styles

    for m in methods:  # warm-up (first-call allocations, lazy CUDA init): timings measure the steady state
        if m != "gram" and runnable(m, inputs.clips[0], styles[0]):
            stylize(m, inputs.clips[0], styles[0], 0)

    # ---- the main loop: every input clip x target style x method, then the real clips
    rows: list[dict] = []
    timing: dict[str, list[tuple[float, int]]] = {m: [] for m in methods}
    fig_clip = inputs.clips[min(int(ecfg["figure_clip"]), len(inputs.clips) - 1)]
    fig5: dict[str, dict[str, np.ndarray]] = {s: {} for s in styles}
    sample_names = {c.name for c in inputs.clips[: int(ecfg["sample_clips"])]}
    gif_styles = set(styles[: int(ecfg["sample_gif_styles"])])
    gifs: list[tuple[Path, str]] = []
    jobs = [(c, s, m) for c in inputs.clips for s in styles for m in methods if runnable(m, c, s)]
    n_real = sum(len(cs) for _, cs in real.values())
    bar = tqdm(total=len(jobs) + n_real, desc="evaluate", unit="run", file=sys.stderr, disable=not progress,
               dynamic_ncols=True, mininterval=1.0)  # fmt: skip
    for k, (clip, style, method) in enumerate(jobs):
        bar.set_postfix_str(f"{method} -> {style}", refresh=False)
        if device.type == "cuda":
            torch.cuda.synchronize(device)
        t0 = time.perf_counter()
        out = stylize(method, clip, style, k)
        if device.type == "cuda":
            torch.cuda.synchronize(device)
        seconds = time.perf_counter() - t0
        if out.shape != clip.features.shape:
            raise ValueError(f"{method} returned {out.shape} for clip {clip.name} of shape {clip.features.shape}")
        row = measure(method, style, clip, out, clip.features.astype(np.float64))
        row.update(ms=seconds * 1e3, fps=out.shape[0] / seconds if seconds > 0 else math.nan)
        rows.append(row)
        timing[method].append((seconds, out.shape[0]))
        if clip.name == fig_clip.name:
            fig5[style][method] = out
        if clip.name in sample_names and not row["error"]:
            gif = _write_sample(clip, out, method, style, out_dir / "samples", ecfg, style in gif_styles)
            if gif is not None:
                gifs.append((gif, f"{method} → {style} ({clip.name})"))
        bar.update(1)
    for clip in inputs.clips[: int(ecfg["sample_clips"])]:
        _write_sample(clip, clip.features, "input", "", out_dir / "samples", ecfg, False)
    for style, (split, clips) in real.items():
        if split != "test":
            notes.append(f"real rows of {style!r} use its {split} clips (it has no test clips)")
        for clip in clips:
            bar.set_postfix_str(f"real {style}", refresh=False)
            rows.append(measure("real", style, clip, clip.features.astype(np.float64), None))
            bar.update(1)
    bar.close()

    # ---- tables
    summary_rows = summarise(rows, measure.fmd(), [*methods, "real"], styles, neutral)
    timing_rows = [
        {"method": m, "device": "cpu" if m in ("gram", "identity") else str(device), "runs": len(v),
         "ms_per_clip": 1e3 * sum(s for s, _ in v) / len(v),
         "frames_per_s": sum(n for _, n in v) / max(1e-12, sum(s for s, _ in v))}
        for m, v in timing.items() if v
    ]  # fmt: skip
    export_max = _max([r["export_bone_err_max"] for r in rows])
    if not export_max <= 1e-6:
        notes.append(f"EXPORT CHECK FAILED: the exported bone-length error is {export_max:.3g} m (> 1e-6 m)")
    bad = [f"{r['method']}/{r['style']}/{r['clip']}" for r in rows if r["error"]]
    if bad:
        notes.append(f"{len(bad)} output(s) were not finite and are not measured: {', '.join(bad[:10])}")
    write_metrics(rows, out_dir / "metrics.parquet")
    write_text(out_dir / "summary.csv", csv_text(summary_rows, SUMMARY_COLUMNS))

    # ---- figures
    figure_list = _figures(out_dir / "figures", fps, styles, methods, fig_clip, fig5, inputs.clips, measure,
                           summary_rows)  # fmt: skip
    logs = training_logs(models, refine_path, ecfg["training_logs"])
    if logs:
        p = figures.training_curves(out_dir / "figures" / "training_curves.png", logs)
        figure_list.append((p, "training curves (" + ", ".join(v.name for v in logs.values()) + ")"))
    else:
        notes.append("no training log CSVs beside the model files (<stem>.log.csv): no training-curve figure")

    env = {
        "device": str(device) + (f" ({torch.cuda.get_device_name(device)})" if device.type == "cuda" else ""),
        "cpu_threads": torch.get_num_threads(), "python": platform.python_version(), "torch": torch.__version__,
        "machine": platform.machine(), "total_s": time.perf_counter() - t_total,
    }  # fmt: skip
    summary = EvaluationSummary(
        rows=summary_rows, accuracy=judges.accuracy, inputs=f"{len(inputs.clips)} {inputs.split} {neutral!r} clips",
        styles=styles, methods=methods, fps=fps, timing=timing_rows, env=env, export_max=export_max,
        deviation_max=_max([r["export_dev_max_m"] for r in rows]), notes=notes,
        min_style_accuracy=float(ecfg["min_style_accuracy"]),
    )  # fmt: skip
    write_text(out_dir / "summary.md", summary_markdown(summary))
    configs = [("evaluate (resolved)", ecfg)] + ([("workflow config", full_config)] if full_config is not None else [])
    write_report(out_dir / "report.html", summary, figures=figure_list, gifs=gifs[: int(ecfg["report_max_gifs"])],
                 data_counts=data_counts(index), configs=configs)  # fmt: skip
    log(f"evaluation written to {out_dir} in {time.perf_counter() - t_total:.0f} s")
    return out_dir


def _write_sample(
    clip: Clip, out: np.ndarray, method: str, style: str, root: Path, ecfg: Mapping, gif: bool
) -> Path | None:
    """samples/<method>/<style>/<clip>.bvh (the exported clip) and, with ``gif``, a GIF beside the input."""
    folder = root / method / style if style else root / method
    folder.mkdir(parents=True, exist_ok=True)
    positions = feat.decode(out, clip.fps, clip.start)
    bvh.write(positions_to_motion(positions, clip.fps, source=f"{clip.name} {method} {style}".strip()),
              folder / f"{clip.name}.bvh")  # fmt: skip
    if not gif or method not in ecfg["sample_gif_methods"]:
        return None
    from reslgan.preview import write_preview

    path = folder / f"{clip.name}.gif"
    write_preview(feat.decode(clip.features, clip.fps, clip.start), positions, clip.fps, path,
                  f"{clip.name}: {method} -> {style}", preview_fps=float(ecfg["gif_fps"]),
                  max_seconds=float(ecfg["gif_seconds"]), mp4=False, dpi=int(ecfg["gif_dpi"]))  # fmt: skip
    return path


_BAR_METRICS = (
    ("SRA", "SRA (style acc.)"), ("CRA", "CRA (action acc.)"), ("FMD", "FMD"), ("spectral_dist", "spectral dist. (m)"),
    ("traj_err_m", "trajectory err. (m)"), ("joint_vel_err", "joint vel. err. (m/s)"),
    ("skating_ratio", "skating ratio"), ("raw_bone_err_mean", "raw bone err. (m)"),
)  # fmt: skip


def _figures(
    fig_dir: Path, fps: float, styles: Sequence[str], methods: Sequence[str], fig_clip: Clip,
    fig5: Mapping[str, Mapping[str, np.ndarray]], clips: Sequence[Clip], measure: Measurer, summary_rows: list[dict],
) -> list[tuple[Path, str]]:  # fmt: skip
    """Figs. 5-7 and the metric bars; returns (path, caption) pairs."""
    out = []
    for style in styles:
        if fig5[style]:
            p = figures.time_domain(fig_dir / f"fig5_time_{style}.png", fps, fig_clip.features, fig5[style],
                                    f"Fig. 5: trunk joints, {fig_clip.name} -> {style}")  # fmt: skip
            out.append((p, f"Fig. 5, {style}: hips, spine, neck and head over time (local height and forward offset)"))
    for style in styles:
        ref = measure.refs.get(style)
        # identity's spectrum is the input's (drawn as "input"), so it is left out.
        spectra = {m: np.mean(measure.spectra[(m, style)], axis=0) for m in methods
                   if (m, style) in measure.spectra and m != "identity"}  # fmt: skip
        if ref is None or not spectra:
            continue
        grid = metrics.frequency_grid(*measure.spectrum_args)
        input_spec = metrics.mean_spectrum([c.features for c in clips], fps, ref.key_joints, *measure.spectrum_args)
        p = figures.frequency_domain(fig_dir / f"fig6_spectrum_{style}.png", grid, {"input": input_spec, **spectra},
                                     ref.spectrum, ref.key_joints, f"Fig. 6: key-joint spectra, {style}")  # fmt: skip
        out.append((p, f"Fig. 6, {style}: key-joint Fourier magnitude (mean over clips) vs the style's exemplars"))
    overall = [r for r in summary_rows if r["style"] == "all"]
    ablation = [m for m in ("reslgan", "no_recon", "no_refine") if m in methods]
    if len(ablation) >= 2:
        p = figures.grouped_bars(fig_dir / "fig7_ablation.png", overall, _BAR_METRICS, ablation,
                                 "Fig. 7: ablation (means over styles and clips)")  # fmt: skip
        out.append((p, "Fig. 7: the full model vs without reconstruction loss vs without refine net"))
    p = figures.grouped_bars(fig_dir / "metrics_by_method.png", overall, _BAR_METRICS, [*methods, "real"],
                             "metrics per method (means over styles and clips)")  # fmt: skip
    out.append((p, "the metrics of every method (real: real clips of the target styles)"))
    return out
