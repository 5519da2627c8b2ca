"""Batch stylization: many BVH files into many styles, in worker processes, reporting bad inputs.

The CLI's ``reslgan stylize IN1 IN2 DIR/ -o OUTDIR/`` and the workflow's ``results/stylized`` both call
``stylize_batch``; the files go through ``stylize.stylize_files`` (the path ``stylize_file`` takes: read,
``stylize_clips``, ``export_clip``) a chunk of inputs at a time, so the networks run on many clips together and
a batch output equals the single-file output for that input and style (to float rounding, 1e-5 m).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from reslgan.inference.bundled import resolve_model
from reslgan.inference.engine import TrainedModel
from reslgan.inference.options import DEFAULT, StylizeOptions
from reslgan.inference.stylize import FileJob, StylizeReport, check_style, load_model, stylize_files

#: Inputs per ``stylize_files`` call: enough clips for the batched networks, few enough to keep memory small.
CHUNK = 16


@dataclass
class BatchResult:
    """What ``stylize_batch`` did: a report per written file, and (input, one-line message) per failure."""

    reports: list[StylizeReport] = field(default_factory=list)
    failed: list[tuple[str, str]] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def frames(self) -> int:
        return sum(r.frames for r in self.reports)

    @property
    def motion_seconds(self) -> float:
        """How long the written motion plays, summed over the files (each at its own frame rate)."""
        return sum(r.frames / r.fps for r in self.reports)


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


def _stylize_chunk(
    model: TrainedModel, jobs: list[FileJob], options: StylizeOptions
) -> tuple[list[StylizeReport], list[tuple[str, str]]]:
    """``stylize_files`` of a chunk of inputs: the reports, and (input, one-line message) per failed input."""
    done, failed = stylize_files(model, jobs, options)
    messages = []
    for path, exc in failed:
        message = " ".join(str(exc).split())
        messages.append((str(path), message if str(path) in message else f"{path}: {message}"))
    return [report for _, report in done], messages


_WORKER_MODEL: TrainedModel | None = None


def _worker_init(model_path: str) -> None:
    global _WORKER_MODEL
    _WORKER_MODEL = load_model(model_path)


def _worker_task(args: tuple) -> tuple[list[StylizeReport], list[tuple[str, str]]]:
    assert _WORKER_MODEL is not None
    return _stylize_chunk(_WORKER_MODEL, *args)


def stylize_batch(
    model: TrainedModel | str | os.PathLike | None,
    styles: list[str],
    inputs: list[str | os.PathLike],
    out_dir: str | os.PathLike,
    options: StylizeOptions = DEFAULT,
    *,
    progress: bool = True,
    on_error=None,
    jobs: int = 1,
) -> BatchResult:
    """Stylise many BVH files (files or folders) into every style: ``OUTDIR/<style>/<input name>.bvh``, as
    ``options`` say (``StylizeOptions``: each input on its own rig by default).

    ``model``: a loaded model or a model file (None: the bundled model), loaded once here and once per worker.
    Each input is read and retargeted once for all its styles, and ``CHUNK`` inputs go through the networks
    together. ``jobs`` > 1 runs that many worker processes (each loading the model file once): every input is
    independent, so the files are the same for any ``jobs``. The workers are spawned, so a script that calls this
    with ``jobs`` > 1 needs the usual ``if __name__ == "__main__":`` guard (the CLI and the workflow script have
    it). A bad input (unreadable BVH, unknown skeleton, too short) is reported (``on_error(input, message)`` as it
    happens, and in ``failed``) and skipped; the rest finish. Every file is written atomically, so a failure never
    leaves a half-written output. Unknown styles fail before any work.
    """
    t_start = time.perf_counter()
    model_path = None if isinstance(model, TrainedModel) else resolve_model(model)
    loaded = load_model(model_path) if model_path is not None else model
    for style in styles:
        check_style(loaded, style)
    files, bad = collect_inputs(list(inputs))
    result = BatchResult(failed=list(bad))
    for item in bad:
        if on_error is not None:
            on_error(*item)
    targets = output_paths(files, styles, Path(out_dir))
    jobs_ = [FileJob(path, {s: targets[(path, s)] for s in styles}) for path in files]
    chunk = max(1, min(CHUNK, -(-len(jobs_) // max(1, int(jobs)))))  # every worker gets work
    tasks = [(jobs_[k : k + chunk], options)
             for k in range(0, len(jobs_), chunk)]  # fmt: skip
    bar = _progress(len(files) * len(styles), progress)

    def collect(reports: list[StylizeReport], failures: list[tuple[str, str]]) -> None:
        result.reports.extend(reports)
        for failure in failures:
            result.failed.append(failure)
            if on_error is not None:
                on_error(*failure)
        bar.update(len(reports) + len(failures) * len(styles))

    jobs = max(1, min(int(jobs), len(tasks)))
    if jobs == 1:
        for task in tasks:
            collect(*_stylize_chunk(loaded, *task))
    else:
        if model_path is None:
            raise ValueError("stylize_batch with jobs > 1 needs the model file, not a loaded model")
        from concurrent.futures import ProcessPoolExecutor
        from multiprocessing import get_context

        with ProcessPoolExecutor(jobs, mp_context=get_context("spawn"), initializer=_worker_init,
                                 initargs=(str(model_path),)) as pool:  # fmt: skip
            for reports, failures in pool.map(_worker_task, tasks):
                collect(reports, failures)
    bar.close()
    result.seconds = time.perf_counter() - t_start
    return result


class _NoBar:
    def update(self, n: int) -> None:
        pass

    def close(self) -> None:
        pass


def _progress(total: int, show: bool):
    """A tqdm bar when asked and tqdm is installed (it is not part of the inference install), else nothing."""
    if show:
        try:
            from tqdm import tqdm
        except ImportError:
            return _NoBar()
        return tqdm(total=total, desc="stylize", unit="file", dynamic_ncols=True, mininterval=0.5)
    return _NoBar()


LIBRARY_FIELDS = ("input", "style", "output", "frames", "fps", "family", "raw_bone_error_m", "skating_input",
                  "skating_before", "skating_after", "contacts_kept", "posture_m")  # fmt: skip


def stylize_library(
    model_path: str | os.PathLike | None,
    inputs: list[str | os.PathLike],
    out_dir: str | os.PathLike,
    options: StylizeOptions = DEFAULT,
    *,
    styles: list[str] | None = None,
    on_bad_input: str = "skip",
    progress: bool = True,
    jobs: int = 1,
) -> BatchResult:
    """The workflow's batch stylization: ``stylize_batch`` into ``out_dir``, plus ``index.tsv`` (one row per
    written file) and ``rejects.tsv`` (file, stage, reason). ``styles`` None: every style of the model.
    ``on_bad_input="fail"`` stops with the first bad input's message (the files written so far stay).
    """
    from reslgan.common.atomic import write_tsv

    if on_bad_input not in ("skip", "fail"):
        raise ValueError(f"on_bad_input must be 'skip' or 'fail', got {on_bad_input!r}")
    if not inputs:
        raise ValueError("stylize.inputs is empty: name the BVH files or folders to stylize in the config")
    model = load_model(model_path)
    out = Path(out_dir)

    def fail_fast(path: str, message: str) -> None:
        if on_bad_input == "fail":
            raise ValueError(f"stylize failed (on_bad_input: fail): {message}")

    result = stylize_batch(model if jobs == 1 else model_path, list(styles or model.styles), inputs, out, options,
                           progress=progress, on_error=fail_fast, jobs=jobs)  # fmt: skip
    rows = [{k: getattr(r, k) for k in LIBRARY_FIELDS} for r in result.reports]
    write_tsv(out / "index.tsv", rows, LIBRARY_FIELDS)
    write_tsv(out / "rejects.tsv", [{"file": f, "stage": "stylize", "reason": m} for f, m in result.failed],
              ("file", "stage", "reason"))  # fmt: skip
    return result
