"""Pretraining of the refine net R: reconstruct real train windows of every style (Adam, MSE).

R learns what natural motion looks like; the GAN later keeps it frozen. Resumable: rerunning after a
crash continues from the newest checkpoint and ends with the same weights as an uninterrupted run.
"""

from __future__ import annotations

import hashlib
import sys
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from tqdm import tqdm

from reslgan.models import RefineConfig, RefineNet, save_refine
from reslgan.train import TrainingDivergedError, resolve_config, resolve_device, total_steps
from reslgan.train import checkpoint as ck
from reslgan.train.data import RefineBatches, load_window_set

LOG_FIELDS = ("step", "epoch", "loss", "val_loss", "lr", "seconds", "data_wait_s")
CURVE_COLUMNS = ("loss", "val_loss")


def stats_fingerprint(mean: np.ndarray, std: np.ndarray, n_windows: int, window: int) -> str:
    """Short hash of what the run trains on (a changed dataset makes old checkpoints stale)."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(mean, np.float32).tobytes())
    h.update(np.ascontiguousarray(std, np.float32).tobytes())
    h.update(f"{n_windows}x{window}".encode())
    return h.hexdigest()[:16]


def seed_everything(seed: int) -> None:
    import random

    random.seed(seed)
    np.random.seed(seed % 2**32)  # noqa: NPY002 (seed the legacy global RNG too)
    torch.manual_seed(seed)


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


def refine_step(model: RefineNet, opt: torch.optim.Optimizer, x: torch.Tensor, step: int = 0, epoch: int = 0,
                ckpt_dir: Path | None = None) -> float:  # fmt: skip
    """One Adam step on the reconstruction MSE of batch ``x``; stops on a non-finite loss."""
    loss = F.mse_loss(model(x), x)
    if not torch.isfinite(loss):
        last = ck.list_checkpoints(ckpt_dir) if ckpt_dir is not None else []
        raise TrainingDivergedError(
            f"refine pretraining: loss is {loss.item()} at step {step} (epoch {epoch}); stopped. "
            f"Last good checkpoint: {last[-1] if last else 'none'}"
        )
    opt.zero_grad(set_to_none=True)
    loss.backward()
    opt.step()
    return loss.item()


@torch.no_grad()
def _val_loss(model: RefineNet, windows: torch.Tensor, batch: int = 256) -> float:
    model.eval()
    total = 0.0
    for i in range(0, windows.shape[0], batch):
        x = windows[i : i + batch]
        total += float(F.mse_loss(model(x), x, reduction="sum"))
    model.train()
    return total / max(1, windows.numel())


def pretrain_refine(
    index_path: Path, stats_path: Path, out_path: Path, log_path: Path, curve_path: Path,
    cfg: dict, seed: int, device: str = "auto", threads: int | None = None,
) -> Path:  # fmt: skip
    """Train R on all train windows; write the refine model file, CSV log and curve. Returns ``out_path``."""
    cfg = resolve_config(cfg)
    rc = cfg["refine"]
    dev = resolve_device(device, threads)
    out_path = Path(out_path)
    seed_everything(seed)
    train = load_window_set(index_path, stats_path, "train", dev)
    val = load_window_set(index_path, stats_path, "val", dev)
    val_windows = val.windows if val.n else train.windows[: min(train.n, 256)]
    batches = RefineBatches(train, int(rc["batch_size"]), seed)
    n_steps = total_steps(rc, batches.steps_per_epoch)
    styles = sorted(set(train.styles.tolist()))

    model_cfg = RefineConfig(channels=tuple(rc["channels"]), kernel=int(rc["kernel"]), pool=int(rc["pool"]),
                             dropout=float(rc["dropout"]))  # fmt: skip
    model = RefineNet(model_cfg).to(dev)
    opt = torch.optim.Adam(model.parameters(), lr=float(rc["lr"]))

    ckpt_dir = ck.checkpoint_dir(out_path)
    identity = {"kind": "refine", "config": cfg, "seed": seed,
                "data": stats_fingerprint(train.mean, train.std, train.n, train.window)}  # fmt: skip
    start = 0
    found = resume_or_clear(ckpt_dir, identity)
    if found is not None:
        state, _ = found
        model.load_state_dict(state["model"])
        opt.load_state_dict(state["optimizer"])
        ck.set_rng_state(state["rng"])
        start = int(state["step"])
    tqdm.write(f"[reslgan] refine pretraining on {dev} ({torch.get_num_threads()} CPU threads; "
               f"{train.n} train / {val.n} val windows of "
               f"{train.window} frames, {n_steps} steps, {batches.steps_per_epoch}/epoch"
               f"{f', resuming at step {start}' if start else ''})", file=sys.stderr)  # fmt: skip
    sidecar = {**identity, "stats_path": str(stats_path), "mean": train.mean, "std": train.std,
               "styles": styles, "device": str(dev)}  # fmt: skip

    log = ck.CsvLog(ckpt_dir / "log.csv", LOG_FIELDS)
    ckpt_dir.mkdir(parents=True, exist_ok=True)
    log.start(start)
    model.train()
    bar = tqdm(total=n_steps, initial=start, desc="refine", dynamic_ncols=True, mininterval=1.0, file=sys.stderr)
    every, keep, val_every = int(rc["checkpoint_every"]), int(rc["keep_checkpoints"]), int(rc["val_every"])
    try:
        for step in range(start, n_steps):
            t0 = time.perf_counter()
            epoch, x = batches.batch(step)
            t1 = time.perf_counter()
            done = step + 1
            loss = refine_step(model, opt, x, done, epoch, ckpt_dir)
            val_loss = _val_loss(model, val_windows) if done % val_every == 0 or done == n_steps else None
            if dev.type == "cuda":
                torch.cuda.synchronize()
            row = {"step": done, "epoch": epoch, "loss": loss, "val_loss": val_loss,
                   "lr": opt.param_groups[0]["lr"], "seconds": time.perf_counter() - t0, "data_wait_s": t1 - t0}
            log.write(row)  # fmt: skip
            bar.update(1)
            if done % 10 == 0 or val_loss is not None:
                bar.set_postfix(loss=f"{row['loss']:.4f}", **({"val": f"{val_loss:.4f}"} if val_loss else {}))
            if done % every == 0 or done == n_steps:
                log.flush()
                state = {"model": model.state_dict(), "optimizer": opt.state_dict(), "rng": ck.rng_state()}
                ck.save_checkpoint(ckpt_dir, done, state, sidecar, keep)
    finally:
        bar.close()
        log.close()

    model.eval()
    meta = {
        "refine_config": model_cfg.to_dict(), "mean": train.mean.tolist(), "std": train.std.tolist(),
        "fps": float(cfg["fps"]), "window": train.window, "styles": styles, "config": cfg, "seed": seed,
        "stats_path": str(stats_path), "device": str(dev), "steps": n_steps,
        "final_val_loss": _val_loss(model, val_windows),
    }  # fmt: skip
    save_refine(out_path, model.cpu(), ck.json_roundtrip(meta))
    log.publish(Path(log_path))
    ck.plot_curves(Path(log_path), Path(curve_path), CURVE_COLUMNS, f"refine net pretraining ({dev})")
    return out_path
