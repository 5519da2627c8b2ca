"""The one training loop: steps, checkpoints, resume, NaN guard, progress bar, CSV log and loss curves.

Refine pretraining and GAN training differ only in their step (``Run.step``) and what they save; the
loop around it is this module. Why one loop: resume and the NaN guard are the parts that must be
right, and written twice they drift apart. Batches are a pure function of (seed, epoch, step), so a
resumed run sees exactly the batches an uninterrupted one would have and ends bit-identically (tested
by SIGKILL). The CSV log lives in the checkpoint folder (an output Snakemake deletes after a failure
would lose the rows before the crash) and is copied to the requested path at the end.
"""

from __future__ import annotations

import hashlib
import random
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from reslgan.common.plots import loss_curves
from reslgan.train import TrainingDivergedError
from reslgan.train import checkpoint as ck


class NonFiniteLoss(ArithmeticError):
    """Raised by a step whose loss is NaN or infinite; the loop turns it into ``TrainingDivergedError``."""

    def __init__(self, what: str, value: float, bad: str) -> None:
        super().__init__(f"{what} loss is {value}")
        self.what, self.value, self.bad = what, value, bad


def check_finite(what: str, total: torch.Tensor, parts: dict[str, torch.Tensor]) -> None:
    """Raise ``NonFiniteLoss`` naming the bad parts when ``total`` is not finite."""
    if torch.isfinite(total):
        return
    bad = ", ".join(f"{k}={v.item()}" for k, v in parts.items() if not torch.isfinite(v))
    raise NonFiniteLoss(what, total.item(), bad)


def seed_everything(seed: int) -> None:
    """Seed python, numpy's legacy global RNG and torch (what user code may touch besides our own streams)."""
    random.seed(seed)
    np.random.seed(seed % 2**32)  # noqa: NPY002
    torch.manual_seed(seed)


def file_hash(path: Path) -> str:
    """Short sha256 of a file (the refine net a GAN run depends on)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def stats_fingerprint(mean: np.ndarray, std: np.ndarray, n_windows: int, window: int) -> str:
    """Short hash of what the run trains on (a changed dataset makes old checkpoints stale)."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(mean, np.float32).tobytes())
    h.update(np.ascontiguousarray(std, np.float32).tobytes())
    h.update(f"{n_windows}x{window}".encode())
    return h.hexdigest()[:16]


def resume_or_clear(ckpt_dir: Path, identity: dict) -> tuple[dict, dict] | None:
    """The newest checkpoint when it belongs to this exact run; otherwise clear stale ones and None."""
    found = ck.latest_checkpoint(ckpt_dir)
    if found is None:
        return None
    state, sidecar = found
    if ck.json_roundtrip(identity) != {k: sidecar.get(k) for k in identity}:
        tqdm.write(f"[reslgan] {ckpt_dir}: checkpoints are from a different run (config, seed or data); "
                   "starting over", file=sys.stderr)  # fmt: skip
        ck.clear_checkpoints(ckpt_dir)
        return None
    return state, sidecar


@dataclass
class Run:
    """One training run as the loop sees it.

    ``step(k)`` does 0-based step k and returns its logged values (``log_fields``, and ``data_wait_s``: the
    seconds spent waiting for the batch; the loop adds ``step`` and ``seconds``);
    ``state()`` / ``load_state(s)`` are what a checkpoint holds besides the RNGs; ``identity`` decides
    whether existing checkpoints belong to this run.
    """

    name: str  # progress-bar and message prefix: "refine", "gan[full]"
    out_path: Path
    n_steps: int
    steps_per_epoch: int
    step: Callable[[int], dict]
    state: Callable[[], dict]
    load_state: Callable[[dict], None]
    identity: dict
    sidecar: dict
    log_fields: Sequence[str]
    checkpoint_every: int
    keep_checkpoints: int
    describe: str = ""  # what the start message says about the data
    postfix: Sequence[str] = ()  # logged values shown on the progress bar
    cuda: bool = False
    resumed_at: int = field(default=0, init=False)


def run_loop(run: Run) -> int:
    """Train ``run`` to its last step, resuming from its newest valid checkpoint; returns the step it resumed at."""
    ckpt_dir = ck.checkpoint_dir(run.out_path)
    start = 0
    found = resume_or_clear(ckpt_dir, run.identity)
    if found is not None:
        state, _ = found
        run.load_state(state)
        ck.set_rng_state(state["rng"])
        start = int(state["step"])
    run.resumed_at = start
    tqdm.write(f"[reslgan] {run.name}: {run.describe}, {run.n_steps} steps ({torch.get_num_threads()} CPU threads)"
               f"{f', resuming at step {start}' if start else ''}", file=sys.stderr)  # fmt: skip
    log = ck.CsvLog(ckpt_dir / "log.csv", ("step", *run.log_fields, "seconds", "data_wait_s"))
    ckpt_dir.mkdir(parents=True, exist_ok=True)
    log.start(start)
    bar = tqdm(total=run.n_steps, initial=start, desc=run.name, dynamic_ncols=True, mininterval=1.0, file=sys.stderr)
    try:
        for step in range(start, run.n_steps):
            done = step + 1
            t0 = time.perf_counter()
            try:
                values = run.step(step)
            except NonFiniteLoss as exc:
                last = ck.list_checkpoints(ckpt_dir)
                raise TrainingDivergedError(
                    f"{run.name}: {exc.what} loss is {exc.value} at step {done} (epoch {step // run.steps_per_epoch})"
                    f"{f' [{exc.bad}]' if exc.bad else ''}; stopped. "
                    f"Last good checkpoint: {last[-1] if last else 'none'}"
                ) from None
            if run.cuda:
                torch.cuda.synchronize()
            log.write({"step": done, **values, "seconds": time.perf_counter() - t0})
            bar.update(1)
            if run.postfix and (done % 10 == 0 or values.get("val_loss") is not None):
                bar.set_postfix({k: f"{values[k]:.4g}" for k in run.postfix if values.get(k) is not None})
            if done % run.checkpoint_every == 0 or done == run.n_steps:
                log.flush()
                ck.save_checkpoint(ckpt_dir, done, {**run.state(), "rng": ck.rng_state()}, run.sidecar,
                                   run.keep_checkpoints)  # fmt: skip
    finally:
        bar.close()
        log.close()
    return start


def publish(run: Run, log_path: Path, curve_path: Path, columns: Sequence[str], title: str) -> None:
    """Copy the run's log to ``log_path`` and draw its loss curves to ``curve_path``."""
    ck.CsvLog(ck.checkpoint_dir(run.out_path) / "log.csv", ()).publish(Path(log_path))
    loss_curves(log_path, curve_path, columns, title)
