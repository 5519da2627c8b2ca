"""Run state on disk: resumable checkpoints and the per-step CSV log.

A checkpoint holds only tensors and plain data (state_dicts, RNG states as tensors) so
``torch.load(path, weights_only=True)`` reads it, plus a JSON sidecar (config, seed, step, ...) for
people and for the staleness check. Both are written atomically, the sidecar first, so the newest
``step_*.pt`` is always complete. The CSV log lives in the checkpoint folder too (an output that
Snakemake deletes after a failure would otherwise lose the rows before the crash) and is copied to
the requested log path when training ends.
"""

from __future__ import annotations

import csv
import json
import math
import random
import shutil
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch

from reslgan.common.atomic import atomic_output, write_text
from reslgan.train.models import save_torch


def checkpoint_dir(out_path: str | Path) -> Path:
    """``results/x/model.pt`` -> ``results/x/model.ckpt/``."""
    out_path = Path(out_path)
    return out_path.parent / (out_path.stem + ".ckpt")


def rng_state() -> dict:
    """Every RNG the training touches (torch CPU and CUDA, numpy, python), as tensors and plain values."""
    np_state = np.random.get_state()  # noqa: NPY002 (the legacy global RNG is what user code may touch)
    py_version, py_keys, py_gauss = random.getstate()
    state = {
        "torch": torch.get_rng_state(),
        "numpy_keys": torch.from_numpy(np.asarray(np_state[1], dtype=np.int64)),
        "numpy_pos": int(np_state[2]),
        "numpy_has_gauss": int(np_state[3]),
        "numpy_gauss": float(np_state[4]),
        "python_version": int(py_version),
        "python_keys": torch.tensor(py_keys, dtype=torch.int64),
        "python_gauss": py_gauss,
    }
    if torch.cuda.is_available() and torch.cuda.is_initialized():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def set_rng_state(state: dict) -> None:
    """Restore what ``rng_state`` captured."""
    torch.set_rng_state(state["torch"])
    keys = state["numpy_keys"].numpy().astype(np.uint32)
    legacy = ("MT19937", keys, state["numpy_pos"], state["numpy_has_gauss"], state["numpy_gauss"])
    np.random.set_state(legacy)  # noqa: NPY002
    random.setstate((state["python_version"], tuple(int(k) for k in state["python_keys"]), state["python_gauss"]))
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


def _ckpt_name(step: int) -> str:
    return f"step_{step:09d}"


def list_checkpoints(ckpt_dir: Path) -> list[Path]:
    """Checkpoint files, oldest first."""
    return sorted(Path(ckpt_dir).glob("step_*.pt"))


def save_checkpoint(ckpt_dir: Path, step: int, state: dict, sidecar: dict, keep: int = 2) -> Path:
    """Write ``step_<n>.pt`` (+ ``.json``) atomically and prune all but the newest ``keep``."""
    ckpt_dir = Path(ckpt_dir)
    ckpt_dir.mkdir(parents=True, exist_ok=True)
    name = _ckpt_name(step)
    write_text(ckpt_dir / f"{name}.json", json.dumps({**sidecar, "step": step}, indent=2, default=_json_default))
    path = save_torch({**state, "step": step}, ckpt_dir / f"{name}.pt")
    for old in list_checkpoints(ckpt_dir)[: -max(1, keep)]:
        old.unlink(missing_ok=True)
        old.with_suffix(".json").unlink(missing_ok=True)
    return path


def latest_checkpoint(ckpt_dir: Path) -> tuple[dict, dict] | None:
    """The newest checkpoint that loads (``state``, ``sidecar``), or None when there is none."""
    for path in reversed(list_checkpoints(ckpt_dir)):
        try:
            state = torch.load(path, map_location="cpu", weights_only=True)
            sidecar = json.loads(path.with_suffix(".json").read_text())
        except Exception:  # unreadable (should not happen: writes are atomic): try the one before
            continue
        return state, sidecar
    return None


def snapshot_path(ckpt_dir: Path, step: int) -> Path:
    """Where a GAN run keeps its model as it was at ``step`` (an ordinary model file, ``gan.select_every``)."""
    return Path(ckpt_dir) / f"snapshot_{step:09d}.npz"


def clear_checkpoints(ckpt_dir: Path) -> None:
    """Remove this run's checkpoints, snapshots and log (stale: config, seed, data or variant changed)."""
    ckpt_dir = Path(ckpt_dir)
    for path in [*ckpt_dir.glob("step_*.pt"), *ckpt_dir.glob("step_*.json"), *ckpt_dir.glob("snapshot_*.npz"),
                 ckpt_dir / "log.csv"]:  # fmt: skip
        path.unlink(missing_ok=True)


def _json_default(obj: object) -> object:
    if isinstance(obj, np.ndarray | torch.Tensor):
        return np.asarray(obj).tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def json_roundtrip(obj: object) -> object:
    """``obj`` as it will read back from the sidecar (for comparing configs)."""
    return json.loads(json.dumps(obj, default=_json_default))


class CsvLog:
    """Per-step rows appended to ``<ckpt_dir>/log.csv``; trimmed to the resumed step after a crash."""

    def __init__(self, path: Path, fields: Sequence[str]) -> None:
        self.path = Path(path)
        self.fields = list(fields)
        self._fh = None

    def start(self, resume_step: int) -> None:
        """Keep the rows with ``step <= resume_step`` (all later ones belong to the lost run)."""
        rows = []
        if resume_step > 0 and self.path.is_file():
            with open(self.path, newline="") as fh:
                rows = [r for r in csv.DictReader(fh) if r.get("step", "").isdigit() and int(r["step"]) <= resume_step]
        with atomic_output(self.path) as tmp, open(tmp, "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=self.fields, extrasaction="ignore", lineterminator="\n")
            writer.writeheader()
            writer.writerows(rows)
        self._fh = open(self.path, "a", newline="")  # noqa: SIM115 (kept open for the run)
        self._writer = csv.DictWriter(self._fh, fieldnames=self.fields, extrasaction="ignore", lineterminator="\n")

    def write(self, row: dict) -> None:
        self._writer.writerow({k: _fmt(row.get(k)) for k in self.fields})

    def flush(self) -> None:
        if self._fh is not None:
            self._fh.flush()

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def publish(self, dest: Path) -> None:
        """Copy the full log to ``dest`` atomically."""
        self.flush()
        with atomic_output(dest) as tmp:
            shutil.copyfile(self.path, tmp)


def _fmt(value: object) -> object:
    if value is None:
        return ""
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.8g}"
    return value
