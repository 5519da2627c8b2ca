"""Batch stylization: many BVH files into many styles, in worker processes, reporting bad inputs.

The CLI's ``reslgan stylize IN1 IN2 DIR/ -o OUTDIR/`` and the workflow's ``results/stylized`` both call
``stylize_batch``; each file goes through exactly ``stylize.stylize_file``'s path (``stylize_clip``, then
``export_clip``), so a batch output equals the single-file output for that input and style.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from reslgan.models import TrainedModel, check_strength
from reslgan.pace import pace_factor
from reslgan.stylize import StylizeReport, check_style, clip_report, export_clip, load_model, read_input, stylize_clip


@dataclass
class BatchResult:
    """What ``stylize_batch`` did: a report per written file, and (input, one-line message) per failure."""

    reports: list[StylizeReport] = field(default_factory=list)
    failed: list[tuple[str, str]] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def frames(self) -> int:
        return sum(r.frames for r in self.reports)


def collect_inputs(paths: list[str | os.PathLike]) -> tuple[list[Path], list[tuple[str, str]]]:
    """BVH files of ``paths`` (files as given, folders searched recursively for ``*.bvh``, sorted), and the
    paths that are neither (with why), so a missing path is reported like a bad file, not a crash."""
    files: list[Path] = []
    bad: list[tuple[str, str]] = []
    for raw in paths:
        path = Path(raw)
        if path.is_dir():
            found = sorted(p for p in path.rglob("*") if p.is_file() and p.suffix.lower() == ".bvh")
            if not found:
                bad.append((str(path), f"{path}: no .bvh files in this folder"))
            files += found
        elif path.is_file():
            files.append(path)
        else:
            bad.append((str(path), f"{path}: No such file or directory"))
    return files, bad


def output_paths(inputs: list[Path], styles: list[str], out_dir: Path) -> dict[tuple[Path, str], Path]:
    """``OUTDIR/<style>/<input name>.bvh`` for every input and style; two inputs with one name are an error."""
    seen: dict[str, Path] = {}
    for path in inputs:
        if path.stem in seen and seen[path.stem] != path:
            raise ValueError(f"two inputs would write the same output name {path.stem}.bvh: {seen[path.stem]} and "
                             f"{path}; stylize them into different output folders")  # fmt: skip
        seen[path.stem] = path
    return {(path, style): out_dir / style / f"{path.stem}.bvh" for path in inputs for style in styles}


def _stylize_one_input(
    model: TrainedModel, path: Path, targets: dict[str, Path], skeleton: str | os.PathLike, fps: float | None,
    fix_feet: bool, strength: float, pace: str | float, threads: int | None,
) -> tuple[list[StylizeReport], tuple[str, str] | None]:  # fmt: skip
    """One input into every style of ``targets`` (style -> output): its reports, or (input, message) on failure."""
    from reslgan.bvh import BVHError
    from reslgan.retarget import RetargetError

    reports: list[StylizeReport] = []
    try:
        t0 = time.perf_counter()
        target, dropped = read_input(path, model.fps, skeleton=skeleton)
        for style, out in targets.items():
            clip = stylize_clip(model, target.positions, model.fps, style, fix_feet=fix_feet, threads=threads,
                                strength=strength, pace=pace)  # fmt: skip
            motion = export_clip(clip, model.fps, fps, out, str(path))
            reports.append(clip_report(clip, motion, target, dropped, style, path, out, model.fps, fix_feet, t0, []))
            t0 = time.perf_counter()
    except (BVHError, RetargetError, ValueError, OSError) as exc:
        message = " ".join(str(exc).split())
        return reports, (str(path), message if str(path) in message else f"{path}: {message}")
    return reports, None


_WORKER_MODEL: TrainedModel | None = None


def _worker_init(model_path: str) -> None:
    global _WORKER_MODEL
    import torch

    torch.set_num_threads(1)
    _WORKER_MODEL = load_model(model_path)


def _worker_task(args: tuple) -> tuple[list[StylizeReport], tuple[str, str] | None]:
    assert _WORKER_MODEL is not None
    return _stylize_one_input(_WORKER_MODEL, *args)


def stylize_batch(
    model: TrainedModel | str | os.PathLike,
    styles: list[str],
    inputs: list[str | os.PathLike],
    out_dir: str | os.PathLike,
    *,
    skeleton: str | os.PathLike = "auto",
    fps: float | None = None,
    fix_feet: bool = True,
    progress: bool = True,
    on_error=None,
    jobs: int = 1,
    strength: float = 1.0,
    pace: str | float = "keep",
) -> BatchResult:
    """Stylise many BVH files (files or folders) into every style: ``OUTDIR/<style>/<input name>.bvh``.

    ``model``: a loaded model or a model file. One model load per process; each input is read and
    retargeted once for all its styles. ``jobs`` > 1 runs that many worker processes (one torch thread each,
    each loading the model file once): every input is independent, so the files are the same for any
    ``jobs``. The workers are spawned, so a script that calls this with ``jobs`` > 1 needs the usual
    ``if __name__ == "__main__":`` guard (the CLI and the workflow script have it). A bad input (unreadable
    BVH, unknown skeleton, too short) is reported (``on_error(input, message)`` as it happens, and in
    ``failed``) and skipped; the rest finish. Every file is written atomically, so a failure never leaves a
    half-written output. Unknown styles and a strength outside [0, 2] fail before any work.
    """
    from tqdm import tqdm

    t_start = time.perf_counter()
    model_path = None if isinstance(model, TrainedModel) else Path(model)
    loaded = load_model(model_path) if model_path is not None else model
    for style in styles:
        check_style(loaded, style)
    check_strength(strength)
    for style in styles:
        pace_factor(pace, style, loaded.paces)
    files, bad = collect_inputs(list(inputs))
    result = BatchResult(failed=list(bad))
    for item in bad:
        if on_error is not None:
            on_error(*item)
    targets = output_paths(files, styles, Path(out_dir))
    tasks = [(path, {s: targets[(path, s)] for s in styles}, skeleton, fps, fix_feet, strength, pace) for path in files]
    bar = tqdm(total=len(files) * len(styles), desc="stylize", unit="file", disable=not progress,
               dynamic_ncols=True, mininterval=0.5)  # fmt: skip

    def collect(reports: list[StylizeReport], failure: tuple[str, str] | None) -> None:
        result.reports.extend(reports)
        if failure is not None:
            result.failed.append(failure)
            if on_error is not None:
                on_error(*failure)
        bar.update(len(styles))

    jobs = max(1, min(int(jobs), len(tasks)))
    if jobs == 1:
        for task in tasks:
            collect(*_stylize_one_input(loaded, *task, 1))
    else:
        if model_path is None:
            raise ValueError("stylize_batch with jobs > 1 needs the model file, not a loaded model")
        from concurrent.futures import ProcessPoolExecutor
        from multiprocessing import get_context

        with ProcessPoolExecutor(jobs, mp_context=get_context("spawn"), initializer=_worker_init,
                                 initargs=(str(model_path),)) as pool:  # fmt: skip
            for reports, failure in pool.map(_worker_task, [(*t, 1) for t in tasks]):
                collect(reports, failure)
    bar.close()
    result.seconds = time.perf_counter() - t_start
    return result


LIBRARY_FIELDS = ("input", "style", "output", "frames", "fps", "family", "raw_bone_error_m", "skating_input",
                  "skating_before", "skating_after")  # fmt: skip


def stylize_library(
    model_path: str | os.PathLike,
    inputs: list[str | os.PathLike],
    out_dir: str | os.PathLike,
    *,
    styles: list[str] | None = None,
    skeleton: str | os.PathLike = "auto",
    fix_feet: bool = True,
    on_bad_input: str = "skip",
    progress: bool = True,
    jobs: int = 1,
) -> BatchResult:
    """The workflow's batch stylization: ``stylize_batch`` into ``out_dir``, plus ``index.tsv`` (one row per
    written file) and ``rejects.tsv`` (file, stage, reason). ``styles`` None: every style of the model.
    ``on_bad_input="fail"`` stops with the first bad input's message (the files written so far stay).
    """
    from reslgan.atomic import write_tsv

    if on_bad_input not in ("skip", "fail"):
        raise ValueError(f"on_bad_input must be 'skip' or 'fail', got {on_bad_input!r}")
    if not inputs:
        raise ValueError("stylize.inputs is empty: name the BVH files or folders to stylize in the config")
    model = load_model(model_path)
    out = Path(out_dir)

    def fail_fast(path: str, message: str) -> None:
        if on_bad_input == "fail":
            raise ValueError(f"stylize failed (on_bad_input: fail): {message}")

    result = stylize_batch(model_path, list(styles or model.styles), inputs, out, skeleton=skeleton,
                           fix_feet=fix_feet, progress=progress, on_error=fail_fast, jobs=jobs)  # fmt: skip
    rows = [{k: getattr(r, k) for k in LIBRARY_FIELDS} for r in result.reports]
    write_tsv(out / "index.tsv", rows, LIBRARY_FIELDS)
    write_tsv(out / "rejects.tsv", [{"file": f, "stage": "stylize", "reason": m} for f, m in result.failed],
              ("file", "stage", "reason"))  # fmt: skip
    return result
