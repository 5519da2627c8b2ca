"""The evaluation stage: stylise the neutral clips of one split with every method and measure them.

Methods: ``reslgan`` (the full model), every other trained variant under its own name (the ablations
``no_recon``, ``with_refine``, ``baseline`` ...), ``identity`` (output = input: the floor of the content
errors), ``offset`` (no network: each input frame plus the style's mean local-pose offset from neutral over
the train walks and turns, root kept, the input performer's own posture dropped as ``reslgan stylize`` drops it
(``evaluate.posture``): the simplest thing that could work, ``reslgan.inference.posture``) and ``gram``
(Gram-matrix optimisation toward the style's real train windows, the classic baseline). Every method gets the
same whole clips and target styles (``gram`` only the first ``gram_max_clips`` clips, walks and turns first:
it is an optimisation per clip) and goes through the same export as ``reslgan stylize``
(``stylize.stylize_clip`` / ``stylize.finish_clip``: IK, foot fix, IK). Real clips of every style are measured
too (method ``real``), the reference for skating, jitter, spectra and FMD.

The steps live in their own modules: ``select`` (inputs), ``judges`` (classifiers), ``measure`` (one output ->
one row), ``aggregate`` (tables, seeds), ``figures`` and ``report``. Outputs in ``out_dir``:
``metrics.parquet`` (one row per method × style × clip, ``measure.ROW_COLUMNS``), ``summary.md`` /
``summary.csv`` / ``headline.csv``, ``classifiers/*.pt``, ``samples/<method>/<style>/<clip>.bvh`` (+ GIFs),
``figures/*.png`` and ``report.html``; ``per_style.csv`` (every method's SRA, pose-only SRA and FMD per style,
walks+turns and runs apart) and ``strength.csv`` (the full model at each of ``evaluate.strengths``: style
against content, so a user can pick ``reslgan stylize --strength`` knowingly). The ``evaluate`` config keys
and defaults: ``reslgan/common/presets/evaluate.yaml``.
"""

from __future__ import annotations

import dataclasses
import platform
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from reslgan.common import __version__, config
from reslgan.common.atomic import write_text
from reslgan.data import features as feat
from reslgan.data.clips import Clip
from reslgan.data.shards import SPLITS, load_index, load_stats, load_windows
from reslgan.evaluate import aggregate, baselines, controls, figures, metrics, turns
from reslgan.evaluate.goals import load_goals
from reslgan.evaluate.judges import Judges, load_judges, train_judges
from reslgan.evaluate.measure import Measurer, Output, StyleReference, style_references
from reslgan.evaluate.report import EvaluationSummary, MotionSample, csv_text, summary_markdown, write_report
from reslgan.evaluate.report import verdict_method as report_method
from reslgan.evaluate.select import data_counts, real_clips, select_inputs
from reslgan.inference import pace, posture, stylize
from reslgan.inference.options import StylizeOptions
from reslgan.inference.pace import action_group
from reslgan.inference.stylize import StylizedClip
from reslgan.mocap import bvh
from reslgan.train import variant_names
from reslgan.train.models import TrainedModel, TrainedRefine, load_refine, load_trained, resolve_device, torch_threads

BASELINE_METHODS = ("identity", "gram", "offset")
#: Clip labels whose first input the report's turn figure shows.
TURN_CLIP_ACTIONS = ("turn",)


def method_name(variant: str) -> str:
    """The evaluation's name of a trained variant: ``full`` is ``reslgan``, the others keep their name."""
    return "reslgan" if variant == "full" else variant


def all_methods() -> tuple[str, ...]:
    return (*(method_name(v) for v in variant_names()), *BASELINE_METHODS)


def resolve_config(cfg: Mapping | None, extra_methods: Sequence[str] = ()) -> dict:
    """``reslgan/common/presets/evaluate.yaml`` overridden by ``cfg`` (the ``evaluate`` section); unknown keys are an
    error. ``extra_methods``: names of models given to ``evaluate`` under a name of their own (``named``)."""
    out = config.merge(config.preset_file("evaluate"), dict(cfg or {}), "evaluate", "evaluate config")
    bad = [m for m in out["methods"] if m not in (*all_methods(), *extra_methods)]
    if bad:
        raise ValueError(f"evaluate.methods: unknown method(s) {bad}; choose from {', '.join(all_methods())}")
    return out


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
    threads: int | None = 1,
    named: Mapping[str, Path] | None = None,
    judges_dir: Path | None = None,
) -> Path:
    """Run the whole evaluation (see the module docstring) and return ``out_dir``.

    ``models`` maps a variant (full, no_recon, ...) to its GAN model file; ``cfg`` is the ``evaluate``
    config section; ``full_config`` (the whole workflow config) is only shown in the report; ``threads``:
    torch CPU threads (the rule's; 1 is fastest for these small nets on a shared machine). ``named``: more model
    files, each measured as the method of its key (the few-shot target's added-style models), beside the variants.
    ``judges_dir``: judges trained beforehand (``judges.train_judge_files``, the workflow's ``judges`` rule) to load
    instead of training them into ``out_dir/classifiers``; they must be cut at the models' frame rate.
    """
    named = dict(named or {})
    clash = sorted(set(named) & set(all_methods()))
    if clash:
        raise ValueError(f"named models {clash} clash with the evaluation's method names")
    ecfg = resolve_config(cfg, tuple(named))
    with torch_threads(threads):
        stores = [Path(p) for p in clip_store_paths]
        return _Evaluation(Path(index_path), Path(stats_path), stores, models, Path(refine_path), Path(out_dir), ecfg,
                           seed, full_config, progress, named, judges_dir).run()  # fmt: skip


class _Evaluation:
    """One evaluation run: its inputs, models, judges and collected rows (``run`` does the steps in order)."""

    def __init__(self, index_path: Path, stats_path: Path, stores: list[Path], models: Mapping[str, Path],
                 refine_path: Path, out_dir: Path, ecfg: dict, seed: int, full_config: Mapping | None,
                 progress: bool, named: Mapping[str, Path] | None = None,
                 judges_dir: Path | None = None) -> None:  # fmt: skip
        self.judges_dir = None if judges_dir is None else Path(judges_dir)
        self.index_path, self.stats_path, self.stores, self.model_paths = index_path, stats_path, stores, models
        self.named = dict(named or {})
        self.refine_path, self.out_dir, self.ecfg, self.seed = refine_path, out_dir, ecfg, seed
        self.full_config, self.progress = full_config, progress
        self.notes: list[str] = []

    def log(self, msg: str) -> None:
        if self.progress:
            tqdm.write(f"[reslgan] {msg}", file=sys.stderr)

    def run(self) -> Path:
        t_total = time.perf_counter()
        ecfg, out_dir = self.ecfg, self.out_dir
        out_dir.mkdir(parents=True, exist_ok=True)
        rng = np.random.default_rng(self.seed)
        self._load_models()
        inputs = select_inputs(load_index(self.index_path), self.stores, self.neutral, ecfg["max_clips"],
                               str(ecfg["split"]))  # fmt: skip
        self.notes += inputs.notes
        index = load_index(self.index_path)
        real = real_clips(index, self.stores, [self.neutral, *self.styles], inputs.split)
        for clip in [*inputs.clips, *(c for _, cs in real.values() for c in cs)]:
            if abs(clip.fps - self.fps) > 1e-6 * self.fps:
                raise ValueError(f"clip {clip.name} is at {clip.fps:g} fps but the models run at {self.fps:g} fps")
        self.log(f"evaluating {len(inputs.clips)} {inputs.split} {self.neutral!r} clips x {len(self.styles)} styles x "
                 f"{self.methods} on {self.device}")  # fmt: skip

        windows = {split: load_windows(self.index_path, split) for split in SPLITS}
        mean, std = load_stats(self.stats_path)
        judges = self._judges(windows, mean, std)
        self.notes += [f"style {s!r} has no train windows: the style classifier cannot recognise it (its SRA is 0)"
                       for s in [self.neutral, *self.styles] if s not in judges.style.classes]  # fmt: skip
        self.refine = load_refine(self.refine_path)
        self.offsets = self._mean_offsets(windows["train"])  # also each style's real posture change
        self.reference = self._neutral_reference(windows["train"])
        refs, ref_notes = style_references([self.neutral, *self.styles], windows["train"], judges, self.refine,
                                           self.fps, ecfg, rng)  # fmt: skip
        self.notes += ref_notes
        measure = Measurer(judges, refs, self.fps, ecfg, postures=self.offsets, spreads=self._spreads(windows["train"]))

        rows, timing, fig_outputs, gifs = self._measure_methods(inputs.clips, refs, measure)
        strength_rows = self._strength_curve(inputs.clips, measure, rows)
        pace_rows = self._pace_table(inputs.clips, measure)
        control_table = self._controls(inputs.clips, judges)
        for style, (split, clips) in real.items():
            if split != inputs.split:
                self.notes.append(f"real rows of {style!r} use its {split} clips (it has no {inputs.split} clips)")
            rows += [measure("real", style, clip, None, content=False) for clip in clips]

        summary_rows = aggregate.summarise(rows, measure.fmd(), [*self.methods, "real"], self.styles, self.neutral)
        headline = aggregate.headline_rows(summary_rows, self.methods)
        for row in headline:
            if row["method"] == "reslgan" and row["group"] == "walk+turn":
                row.update(controls.headline_values(control_table))
        export_max = aggregate.largest([r["export_bone_err_max"] for r in rows])
        if not export_max <= 1e-6:
            self.notes.append(f"EXPORT CHECK FAILED: the exported bone-length error is {export_max:.3g} m (> 1e-6 m)")
        bad = [f"{r['method']}/{r['style']}/{r['clip']}" for r in rows if r["error"]]
        if bad:
            self.notes.append(f"{len(bad)} output(s) were not finite and are not measured: {', '.join(bad[:10])}")
        aggregate.write_metrics(rows, out_dir / "metrics.parquet")
        write_text(out_dir / "summary.csv", csv_text(summary_rows, aggregate.SUMMARY_COLUMNS))
        write_text(out_dir / "headline.csv", csv_text(headline, aggregate.HEADLINE_COLUMNS))
        per_style = aggregate.per_style_rows(summary_rows, self.methods)
        write_text(out_dir / "per_style.csv", csv_text(per_style, aggregate.PER_STYLE_COLUMNS))
        write_text(out_dir / "strength.csv", csv_text(strength_rows, aggregate.STRENGTH_COLUMNS))
        write_text(out_dir / "pace.csv", csv_text(pace_rows, aggregate.PACE_COLUMNS))
        write_text(out_dir / "controls.csv", csv_text(control_table, controls.CONTROL_COLUMNS))

        figure_list = self._figures(inputs.clips, fig_outputs, measure, summary_rows)
        env = {
            "device": str(self.device) + (f" ({torch.cuda.get_device_name(self.device)})"
                                          if self.device.type == "cuda" else ""),
            "cpu_threads": torch.get_num_threads(), "python": platform.python_version(), "torch": torch.__version__,
            "machine": platform.machine(), "total_s": time.perf_counter() - t_total,
        }  # fmt: skip
        summary = EvaluationSummary(
            rows=summary_rows, headline=headline, accuracy=judges.accuracy,
            inputs=f"{len(inputs.clips)} {inputs.split} {self.neutral!r} clips", styles=self.styles,
            methods=self.methods, fps=self.fps, timing=timing, env=env, export_max=export_max,
            deviation_max=aggregate.largest([r["export_dev_max_m"] for r in rows]), notes=self.notes,
            min_style_accuracy=float(ecfg["min_style_accuracy"]), per_style=per_style, strength=strength_rows,
            pace=pace_rows, controls=control_table,
        )  # fmt: skip
        write_text(out_dir / "summary.md", summary_markdown(summary))
        configs = [("evaluate (resolved)", ecfg)] + ([("workflow config", self.full_config)]
                                                     if self.full_config is not None else [])  # fmt: skip
        write_report(out_dir / "report.html", summary, figures=figure_list, gifs=gifs[: int(ecfg["report_max_gifs"])],
                     data_counts=data_counts(index), configs=configs, motion=self._motion(fig_outputs))  # fmt: skip
        self.log(f"evaluation written to {out_dir} in {time.perf_counter() - t_total:.0f} s")
        return out_dir

    # ------------------------------------------------------------------------------------------------ steps

    def _load_models(self) -> None:
        ecfg = self.ecfg
        self.device = resolve_device(str(ecfg["device"]))
        self.trained: dict[str, TrainedModel] = {}
        for variant, path in self.model_paths.items():
            if variant not in variant_names():
                raise ValueError(f"{path}: unknown variant {variant!r} (expected one of {', '.join(variant_names())})")
            self.trained[method_name(variant)] = load_trained(Path(path))  # numpy inference: no device
        for method, path in self.named.items():
            self.trained[method] = load_trained(Path(path))
        if not self.trained:
            raise ValueError("evaluate needs at least one trained model (models is empty)")
        lead = self.trained.get("reslgan") or next(iter(self.trained.values()))
        self.fps = float(lead.fps)
        self.neutral = str(ecfg["neutral_style"] or lead.neutral)
        self.styles = [str(s) for s in (ecfg["styles"] or lead.styles) if str(s) != self.neutral]
        if not self.styles:
            raise ValueError(f"no target style to evaluate (model styles {lead.styles}, neutral {self.neutral!r})")
        self.methods = [m for m in ecfg["methods"] if m in BASELINE_METHODS or m in self.trained]
        self.notes += [f"method {m} skipped: no trained model for it was given"
                       for m in ecfg["methods"] if m not in self.methods]  # fmt: skip
        for m, model in self.trained.items():
            missing = [s for s in self.styles if s not in model.styles]
            if missing:
                self.notes.append(f"{m}: the model does not know style(s) {missing}; those rows are absent")

    def _judges(self, windows: Mapping, mean: np.ndarray, std: np.ndarray) -> Judges:
        """The judges from ``judges_dir``, or trained now into ``classifiers/`` (seeds ``evaluate.judge_seeds``)."""
        if self.judges_dir is None:
            return train_judges(windows, mean, std, self.ecfg, self.out_dir / "classifiers", self.log, self.fps)
        judges = load_judges(self.judges_dir)
        if abs(judges.fps - self.fps) > 1e-6 * self.fps:
            raise ValueError(f"{self.judges_dir}: the judges were trained at {judges.fps:g} fps but the models run at "
                             f"{self.fps:g} fps")  # fmt: skip
        self.notes.append(f"judges loaded from {self.judges_dir} (seeds {judges.seeds})")
        return judges

    @staticmethod
    def _walks(train: tuple[np.ndarray, Mapping[str, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
        """The train split's walk and turn windows (N, W, 66) and their styles (N,): what a style's real posture
        and dynamics are read from."""
        windows, columns = train
        walks = np.asarray([action_group(str(a)) == "walk+turn" for a in columns.get("action", [])], bool)
        return np.asarray(windows)[walks], np.asarray(columns.get("style", []), dtype=str)[walks]

    def _mean_offsets(self, train: tuple[np.ndarray, Mapping[str, np.ndarray]]) -> dict[str, np.ndarray]:
        """The ``offset`` baseline's per-style pose offsets (63,) in metres: plain means over train walks and turns."""
        windows, styles = self._walks(train)
        known = [s for s in self.styles if np.any(styles == s)]
        if not np.any(styles == self.neutral) or not known:
            return {}
        offsets = posture.window_posture_offsets(windows, styles, self.neutral, known, "plain")
        return dict(zip(known, offsets, strict=True))

    def _spreads(self, train: tuple[np.ndarray, Mapping[str, np.ndarray]]) -> dict[str, np.ndarray]:
        """Each style's real change of the pose channels' spread over a window (their standard deviation, mean over
        the style's train walks and turns minus the neutral ones'), (63,) m: what ``dynamics_share`` compares with."""
        windows, styles = self._walks(train)
        if not np.any(styles == self.neutral):
            return {}
        spread = np.asarray(windows, np.float64)[..., : feat.N_POSE].std(axis=1)
        base = spread[styles == self.neutral].mean(axis=0)
        return {s: spread[styles == s].mean(axis=0) - base for s in self.styles if np.any(styles == s)}

    def _neutral_reference(self, train: tuple[np.ndarray, Mapping[str, np.ndarray]]) -> posture.NeutralReference | None:
        """How the train split's neutral windows stand at each speed: what the ``offset`` baseline drops an input's
        own posture against (``evaluate.posture``), as ``reslgan stylize`` does against the model's neutral windows."""
        windows, columns = train
        neutral = np.asarray(columns.get("style", []), dtype=str) == self.neutral
        return posture.NeutralReference.of_windows(windows[neutral]) if np.any(neutral) else None

    def _producer(self, refs: Mapping[str, StyleReference]) -> Callable[[str, Clip, str, int], StylizedClip]:
        """``produce(method, clip, style, k)``: the exported stylisation, through the same path as the CLI."""
        ecfg, fps = self.ecfg, self.fps
        fix_feet, posture_mode = bool(ecfg["fix_feet"]), str(ecfg["posture"])
        refine: TrainedRefine = self.refine

        def produce(method: str, clip: Clip, style: str, k: int, strength: float = 1.0,
                    pace: str = "keep") -> StylizedClip:  # fmt: skip
            positions = np.asarray(clip.positions, np.float64)
            if method == "identity":
                return stylize.finish_clip(positions, positions, fps, fix_feet=False)
            if method == "offset":
                out = np.array(clip.features, dtype=np.float64)
                own = posture.performer_posture(out, self.reference, posture_mode)
                out[:, : feat.N_POSE] += self.offsets[style] - (0.0 if own is None else own)
                return stylize.finish_clip(positions, feat.decode(out, fps, clip.start), fps, fix_feet=fix_feet,
                                           dropped=own)  # fmt: skip
            if method == "gram":
                out = baselines.gram_stylize(
                    refine, refine.mean, refine.std, clip.features, list(refs[style].exemplars), fps,
                    iterations=int(ecfg["gram_iterations"]), lr=float(ecfg["gram_lr"]),
                    content_weight=float(ecfg["gram_content_weight"]), style_weight=float(ecfg["gram_style_weight"]),
                    seed=self.seed + k,
                )  # fmt: skip
                return stylize.finish_clip(positions, feat.decode(out, fps, clip.start), fps, fix_feet=fix_feet)
            options = StylizeOptions(fix_feet=fix_feet, strength=strength, pace=pace, posture=posture_mode)
            return stylize.stylize_clip(self.trained[method], positions, fps, style, options)

        self._produce = produce
        return produce

    def _measure_methods(self, clips: list[Clip], refs: Mapping[str, StyleReference], measure: Measurer):
        """Every input clip x target style x method: rows, timing rows, the figure clip's outputs and the GIFs."""
        ecfg = self.ecfg
        produce = self._producer(refs)
        walks_first = sorted(clips, key=lambda c: action_group(c.action) != "walk+turn")  # stable: names within
        gram_clips = {c.name for c in walks_first[: int(ecfg["gram_max_clips"])]}  # the samples' clips among them
        if "gram" in self.methods and len(gram_clips) < len(clips):
            iterations = int(ecfg["gram_iterations"])
            self.notes.append(f"gram runs on the first {len(gram_clips)} of {len(clips)} input clips, walks and "
                              f"turns first (gram_max_clips), {iterations} Adam iterations each")  # fmt: skip

        def runnable(method: str, clip: Clip, style: str) -> bool:
            if method == "gram":
                return clip.name in gram_clips and style in refs
            if method == "offset":
                return style in self.offsets
            return method not in self.trained or style in self.trained[method].styles

        for m in self.methods:  # warm-up (first-call allocations, lazy CUDA init): timings measure the steady state
            if m != "gram" and runnable(m, clips[0], self.styles[0]):
                produce(m, clips[0], self.styles[0], 0)
        chosen = ecfg["figure_clip"]
        fig_clip = walks_first[0] if chosen is None else clips[min(int(chosen), len(clips) - 1)]
        # the turn figure's clip: the first input labelled a turn, shown for the verdict's model
        turn_clip = next((c for c in clips if c.action in TURN_CLIP_ACTIONS), None)
        lead = report_method(self.methods)
        self.turn_outputs: dict[str, np.ndarray] = {}
        samples = walks_first[: int(ecfg["sample_clips"])]
        sample_names = {c.name for c in samples}
        gif_styles = set(self.styles[: int(ecfg["sample_gif_styles"])])
        jobs = [(c, s, m) for c in clips for s in self.styles for m in self.methods if runnable(m, c, s)]
        rows: list[dict] = []
        timing: dict[str, list[tuple[float, int]]] = {m: [] for m in self.methods}
        fig_outputs: dict[str, dict[str, StylizedClip]] = {s: {} for s in self.styles}
        gifs: list[tuple[Path, str]] = []
        bar = tqdm(total=len(jobs), desc="evaluate", unit="run", file=sys.stderr, disable=not self.progress,
                   dynamic_ncols=True, mininterval=1.0)  # fmt: skip
        for k, (clip, style, method) in enumerate(jobs):
            bar.set_postfix_str(f"{method} -> {style}", refresh=False)
            if self.device.type == "cuda":
                torch.cuda.synchronize(self.device)
            t0 = time.perf_counter()
            result = produce(method, clip, style, k)
            seconds = time.perf_counter() - t0
            out = Output.of(result)
            row = measure(method, style, clip, out)
            row.update(ms=seconds * 1e3, fps=clip.n_frames / seconds if seconds > 0 else float("nan"))
            rows.append(row)
            timing[method].append((seconds, clip.n_frames))
            if clip.name == fig_clip.name:
                fig_outputs[style][method] = result
            if turn_clip is not None and clip.name == turn_clip.name and method == lead and not row["error"]:
                self.turn_outputs[style] = np.asarray(result.final)
            if clip.name in sample_names and not row["error"]:
                gif = self._write_sample(clip, result, method, style, style in gif_styles)
                if gif is not None:
                    gifs.append((gif, f"{method} → {style} ({clip.name})"))
            bar.update(1)
        bar.close()
        for clip in samples:
            self._write_sample(clip, produce("identity", clip, self.styles[0], 0), "input", "", False)
        timing_rows = [
            {"method": m, "device": "cpu" if m in BASELINE_METHODS else str(self.device), "runs": len(v),
             "ms_per_clip": 1e3 * sum(s for s, _ in v) / len(v),
             "frames_per_s": sum(n for _, n in v) / max(1e-12, sum(s for s, _ in v))}
            for m, v in timing.items() if v
        ]  # fmt: skip
        self.fig_clip, self.turn_clip = fig_clip, turn_clip
        return rows, timing_rows, fig_outputs, gifs

    def _motion(self, fig_outputs: Mapping[str, Mapping[str, StylizedClip]]) -> MotionSample | None:
        """The report's player: the figure clip (a walk) and the verdict's model's output for every style."""
        lead, clip = report_method(self.methods), self.fig_clip
        outs = {s: np.asarray(o[lead].final) for s, o in fig_outputs.items() if lead in o}
        if not outs:
            return None
        return MotionSample(clip.name, str(lead), self.fps, np.asarray(clip.positions), np.asarray(clip.contacts), outs)

    def _strength_curve(self, clips: list[Clip], measure: Measurer, rows: list[dict]) -> list[dict]:
        """The full model at each of ``evaluate.strengths`` over every input x style: style against content.

        Strength 1 is the model itself (its rows are reused); the others are measured the same way under the
        method name ``reslgan@S``, which only this table shows."""
        if "reslgan" not in self.trained:
            return []
        model = self.trained["reslgan"]
        out = []
        for strength in [float(s) for s in self.ecfg["strengths"]]:
            if strength == 1.0:
                srows = [r for r in rows if r["method"] == "reslgan"]
            else:
                name = f"reslgan@{strength:g}"
                srows = []
                for clip in tqdm(clips, desc=f"strength {strength:g}", unit="clip", file=sys.stderr,
                                 disable=not self.progress, mininterval=1.0):  # fmt: skip
                    for style in (s for s in self.styles if s in model.styles):
                        result = self._produce("reslgan", clip, style, 0, strength)
                        srows.append(measure(name, style, clip, Output.of(result)))
            out += aggregate.strength_rows(strength, srows)
        return out

    def _controls(self, clips: list[Clip], judges: Judges) -> list[dict]:
        """The style controls on the walks and turns (``reslgan.evaluate.controls``), through the CLI's path."""
        if "reslgan" not in self.trained or not self.ecfg["controls_table"]:
            return []
        model, fps = self.trained["reslgan"], self.fps
        fix_feet, posture_mode = bool(self.ecfg["fix_feet"]), str(self.ecfg["posture"])

        def produce(positions: np.ndarray, style: str, options: StylizeOptions) -> StylizedClip:
            options = dataclasses.replace(options, fix_feet=fix_feet, posture=posture_mode)
            return stylize.stylize_clip(model, positions, fps, style, options)

        walks = [np.asarray(c.positions, np.float64) for c in clips if action_group(c.action) == "walk+turn"]
        styles = [s for s in self.styles if s in model.styles]
        self.log(f"style controls on {len(walks)} walks and turns x {len(styles)} styles")
        judge = judges.style
        return controls.control_rows(produce, walks, styles, lambda f: judge.predict(judge.clip_windows(f)), fps)

    def _pace_table(self, clips: list[Clip], measure: Measurer) -> list[dict]:
        """The full model with ``--pace style`` on the walks and turns, per style: style recognised, and whether the
        warp kept the content (path error after arc-length alignment, touch-down order; ``reslgan.inference.pace``)."""
        if "reslgan" not in self.trained or not self.ecfg["pace_table"]:
            return []
        model, fps = self.trained["reslgan"], self.fps
        walks = [c for c in clips if action_group(c.action) == "walk+turn"]
        input_contacts = {c.name: feat.foot_contacts(c.positions, fps) for c in walks}  # once per clip, not per style
        rows = []
        for style in (s for s in self.styles if s in model.styles):
            srows, factor = [], pace.pace_factor("style", style, model.paces)
            for clip in walks:
                result = self._produce("reslgan", clip, style, 0, 1.0, "style")
                # the name keys the measurer's cache of input figures: one warped input per style's pace
                warped = dataclasses.replace(clip, name=f"{clip.name}@pace-{style}", positions=result.input,
                                             features=feat.encode(result.input, fps),
                                             contacts=feat.foot_contacts(result.input, fps))  # fmt: skip
                row = measure("reslgan@pace", style, warped, Output.of(result))
                row["path_err_m"] = pace.arc_length_path_error(clip.positions, result.final)
                row["order_kept"] = float(pace.order_kept(input_contacts[clip.name],
                                                          feat.foot_contacts(result.final, fps), factor, fps))
                srows.append(row)
            rows.append(aggregate.pace_row(style, factor, srows))
        return rows

    def _write_sample(self, clip: Clip, result: StylizedClip, method: str, style: str, gif: bool) -> Path | None:
        """samples/<method>/<style>/<clip>.bvh (the exported clip) and, with ``gif``, a GIF beside the input."""
        ecfg = self.ecfg
        folder = self.out_dir / "samples" / method / style if style else self.out_dir / "samples" / method
        folder.mkdir(parents=True, exist_ok=True)
        bvh.write(result.motion(self.fps, source=f"{clip.name} {method} {style}".strip()), folder / f"{clip.name}.bvh")
        if not gif or method not in ecfg["sample_gif_methods"]:
            return None
        from reslgan.inference.preview import write_preview

        path = folder / f"{clip.name}.gif"
        write_preview(result.input, result.final, self.fps, path, f"{clip.name}: {method} -> {style}",
                      preview_fps=float(ecfg["gif_fps"]), max_seconds=float(ecfg["gif_seconds"]), mp4=False,
                      dpi=int(ecfg["gif_dpi"]))  # fmt: skip
        return path

    def _figures(self, clips: list[Clip], fig_outputs: Mapping[str, Mapping[str, StylizedClip]], measure: Measurer,
                 summary_rows: list[dict]) -> list[tuple[Path, str]]:  # fmt: skip
        """Figs. 5-8, the metric bars and the training curves; returns (path, caption) pairs."""
        fig_dir, fps, clip = self.out_dir / "figures", self.fps, self.fig_clip
        out = []
        for style in self.styles:
            outs = fig_outputs[style]
            if not outs:
                continue
            p = figures.time_domain(fig_dir / f"fig5_time_{style}.png", fps, clip.features,
                                    {m: feat.encode(r.final, fps) for m, r in outs.items()},
                                    f"Fig. 5: trunk joints, {clip.name} -> {style}")  # fmt: skip
            out.append((p, f"Fig. 5, {style}: hips, spine, neck and head over time (local height and forward offset)"))
            feet = {m: r.final for m, r in outs.items() if m not in BASELINE_METHODS}
            if "reslgan" in outs and outs["reslgan"].before_fix is not None:
                feet["reslgan before foot fix"] = outs["reslgan"].before_fix
            p = figures.feet_time_domain(fig_dir / f"fig8_feet_{style}.png", fps, clip.positions, feet,
                                         np.asarray(clip.contacts), f"Fig. 8: hips and feet, {clip.name} -> {style}")
            out.append((p, f"Fig. 8, {style}: hips height, toe heights and toe speeds, the input's contacts shaded"))
        for style in self.styles:
            ref = measure.refs.get(style)
            # identity's spectrum is the input's (drawn as "input"), so it is left out.
            spectra = {m: np.mean(measure.spectra[(m, style)], axis=0) for m in self.methods
                       if (m, style) in measure.spectra and m != "identity"}  # fmt: skip
            if ref is None or not spectra:
                continue
            grid = metrics.frequency_grid(*measure.spectrum_args)
            input_spec = metrics.mean_spectrum([c.features for c in clips], fps, ref.key_joints,
                                               *measure.spectrum_args)  # fmt: skip
            p = figures.frequency_domain(fig_dir / f"fig6_spectrum_{style}.png", grid,
                                         {"input": input_spec, **spectra}, ref.spectrum, ref.key_joints,
                                         f"Fig. 6: key-joint spectra, {style}")  # fmt: skip
            out.append((p, f"Fig. 6, {style}: key-joint Fourier magnitude (mean over clips) vs the style's exemplars"))
        lead = report_method(self.methods)
        turn = self.turn_clip
        traces = {s: turns.trace(turn.positions, o, fps) for s, o in self.turn_outputs.items()
                  if turn is not None and len(o) == turn.n_frames}  # fmt: skip
        if traces:
            p = figures.turn_trace(fig_dir / "turn_lean_heading.png", fps, traces,
                                   f"{lead} {__version__}: lean and heading on a turn, {turn.name}")  # fmt: skip
            out.insert(0, (p, f"a turn ({turn.name}) made into each style by {lead}: the trunk's lean to the left and "
                              "the body's heading over time, the input dashed, its curve shaded"))
        # The per-style goals are asked of walks and turns; clips of other actions only: all clips.
        group = "walk+turn" if any(r["group"] == "walk+turn" for r in summary_rows) else "all"
        bar_rows = [r for r in summary_rows if r["group"] == group]
        if lead is not None and any(r["method"] == lead and r["style"] != "all" for r in bar_rows):
            goal_lines = {g.column: g.threshold for g in load_goals() if g.column in ("SRA", "SRA_pose")}
            where = "walks and turns" if group == "walk+turn" else "all clips"
            p = figures.style_bars(fig_dir / "style_bars.png", bar_rows, lead, _STYLE_BAR_METRICS, goal_lines,
                                   f"{lead}: style recognised per target style ({where})")  # fmt: skip
            out.insert(0, (p, f"{lead} per target style: SRA and pose-only SRA, the goals dashed"))
        drawn = {s: (np.mean(measure.posture_changes[(lead, s)], axis=0), measure.postures[s]) for s in self.styles
                 if (lead, s) in measure.posture_changes and s in measure.postures}  # fmt: skip
        if drawn:
            base = np.mean(list(measure.input_poses.values()), axis=0)
            p = figures.posture_poses(fig_dir / "style_posture.png", base, drawn,
                                      f"{lead} {__version__}: mean pose, walks and turns")  # fmt: skip
            out.insert(1, (p, f"the posture of each style: the inputs' mean pose (grey), plus {lead}'s mean change "
                              "(red) and plus the real style's mean change from neutral (black, dashed)"))
        overall = [r for r in summary_rows if r["style"] == "all" and r["group"] == "all"]
        ablation = [m for m in self.methods if m not in BASELINE_METHODS]
        if len(ablation) >= 2:
            p = figures.grouped_bars(fig_dir / "fig7_ablation.png", overall, _BAR_METRICS, ablation,
                                     "Fig. 7: ablation (means over styles and clips)")  # fmt: skip
            out.append((p, "Fig. 7: the full model vs its variants (each turns one part off)"))
        p = figures.grouped_bars(fig_dir / "metrics_by_method.png", overall, _BAR_METRICS, [*self.methods, "real"],
                                 "metrics per method (means over styles and clips)")  # fmt: skip
        out.append((p, "the metrics of every method (real: real clips of the target styles)"))
        logs = training_logs(self.model_paths, self.refine_path, self.ecfg["training_logs"])
        if logs:
            p = figures.training_curves(fig_dir / "training_curves.png", logs)
            out.append((p, "training curves (" + ", ".join(v.name for v in logs.values()) + ")"))
        else:
            self.notes.append("no training log CSVs beside the model files (<stem>.log.csv): no training-curve figure")
        return out


_BAR_METRICS = (
    ("SRA", "SRA (style acc.)"), ("SRA_pose", "SRA, pose-only judge"), ("CRA", "CRA (action acc.)"), ("FMD", "FMD"),
    ("traj_end_err_m", "trajectory end err. (m/4 s)"), ("jitter_ratio", "jitter / input's"),
    ("skating_ratio", "skating ratio"), ("joint_vel_err", "joint vel. err. (m/s)"),
)  # fmt: skip


_STYLE_BAR_METRICS = (("SRA", "SRA (style judge)"), ("SRA_pose", "SRA, pose-only judge"))


def training_logs(models: Mapping[str, Path], refine_path: Path, configured: Mapping[str, str]) -> dict[str, Path]:
    """Training log CSVs: the configured ones, else ``<stem>.log.csv`` beside each model."""
    if configured:
        return {str(k): Path(v) for k, v in configured.items() if Path(v).is_file()}
    found = {}
    for name, path in [("refine", Path(refine_path)), *((f"gan_{v}", Path(p)) for v, p in models.items())]:
        candidate = path.with_name(path.stem + ".log.csv")
        if candidate.is_file():
            found[name] = candidate
    return found
