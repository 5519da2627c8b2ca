"""Pretraining of the refine net R: reconstruct real train windows of every style (Adam, MSE).

R learns what natural motion looks like; the GAN later keeps it frozen. Resumable through
``reslgan.train.loop``: rerunning after a crash continues from the newest checkpoint and ends with
the same weights as an uninterrupted run.
"""

from __future__ import annotations

import time
from pathlib import Path

import torch
import torch.nn.functional as F

from reslgan.train import checkpoint as ck
from reslgan.train import resolve_config, total_steps
from reslgan.train.data import RefineBatches, load_window_set
from reslgan.train.loop import Run, check_finite, publish, run_loop, seed_everything, stats_fingerprint
from reslgan.train.models import RefineConfig, RefineNet, resolve_device, save_refine, torch_threads

LOG_FIELDS = ("epoch", "loss", "val_loss", "lr")
CURVE_COLUMNS = ("loss", "val_loss")


def refine_step(model: RefineNet, opt: torch.optim.Optimizer, x: torch.Tensor) -> float:
    """One Adam step on the reconstruction MSE of batch ``x`` (``NonFiniteLoss`` on a NaN/Inf loss)."""
    loss = F.mse_loss(model(x), x)
    check_finite("refine", loss, {})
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
    """Train R on all train windows; write the refine model file, CSV log and curve. Returns ``out_path``.

    ``threads``: torch CPU threads for the run (the Snakemake rule's ``threads``; None keeps torch's setting).
    """
    with torch_threads(threads):
        return _pretrain(Path(index_path), Path(stats_path), Path(out_path), Path(log_path), Path(curve_path),
                         resolve_config(cfg), seed, resolve_device(device))  # fmt: skip


def _pretrain(index_path: Path, stats_path: Path, out_path: Path, log_path: Path, curve_path: Path, cfg: dict,
              seed: int, dev: torch.device) -> Path:  # fmt: skip
    rc = cfg["refine"]
    seed_everything(seed)
    exclude = list(rc["exclude_styles"])
    train = load_window_set(index_path, stats_path, "train", dev, exclude)
    val = load_window_set(index_path, stats_path, "val", dev, exclude)
    val_windows = val.windows if val.n else train.windows[: min(train.n, 256)]
    batches = RefineBatches(train, int(rc["batch_size"]), seed)
    n_steps = total_steps(rc, batches.steps_per_epoch)
    styles = sorted(set(train.styles.tolist()))

    model_cfg = RefineConfig(channels=tuple(rc["channels"]), kernel=int(rc["kernel"]), pool=int(rc["pool"]),
                             dropout=float(rc["dropout"]), upsample=str(rc["upsample"]))  # fmt: skip
    model = RefineNet(model_cfg).to(dev)
    opt = torch.optim.Adam(model.parameters(), lr=float(rc["lr"]))
    val_every = int(rc["val_every"])

    def step(k: int) -> dict:
        t0 = time.perf_counter()
        epoch, x = batches.batch(k)
        wait = time.perf_counter() - t0
        loss = refine_step(model, opt, x)
        done = k + 1
        val_loss = _val_loss(model, val_windows) if done % val_every == 0 or done == n_steps else None
        return {"epoch": epoch, "loss": loss, "val_loss": val_loss, "lr": opt.param_groups[0]["lr"],
                "data_wait_s": wait}  # fmt: skip

    def load_state(state: dict) -> None:
        model.load_state_dict(state["model"])
        opt.load_state_dict(state["optimizer"])

    # Only what R depends on: a gan (or generator, ...) key must not make its checkpoints stale.
    used = {"fps": cfg["fps"], "refine": rc}
    identity = {"kind": "refine", "config": used, "seed": seed,
                "data": stats_fingerprint(train.mean, train.std, train.n, train.window)}  # fmt: skip
    run = Run(
        name="refine", out_path=out_path, n_steps=n_steps, steps_per_epoch=batches.steps_per_epoch, step=step,
        state=lambda: {"model": model.state_dict(), "optimizer": opt.state_dict()}, load_state=load_state,
        identity=identity, sidecar={**identity, "stats_path": str(stats_path), "mean": train.mean, "std": train.std,
                                    "styles": styles, "device": str(dev)},
        log_fields=LOG_FIELDS, checkpoint_every=int(rc["checkpoint_every"]),
        keep_checkpoints=int(rc["keep_checkpoints"]),
        describe=f"on {dev}, {train.n} train / {val.n} val windows of {train.window} frames, "
                 f"{batches.steps_per_epoch} steps/epoch",
        postfix=("loss", "val_loss"), cuda=dev.type == "cuda",
    )  # fmt: skip
    model.train()
    run_loop(run)

    model.eval()
    meta = {
        "refine_config": model_cfg.to_dict(), "mean": train.mean.tolist(), "std": train.std.tolist(),
        "fps": float(cfg["fps"]), "window": train.window, "styles": styles, "config": used, "seed": seed,
        "stats_path": str(stats_path), "device": str(dev), "steps": n_steps,
        "final_val_loss": _val_loss(model, val_windows),
    }  # fmt: skip
    save_refine(out_path, model.cpu(), ck.json_roundtrip(meta))
    publish(run, log_path, curve_path, CURVE_COLUMNS, f"refine net pretraining ({dev})")
    return out_path
