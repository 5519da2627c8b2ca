"""Milliseconds per training step (GAN: G+D, and refine net R) per preset, device and thread count.

Runs the real step code (``GanTrainer.step``, ``refine_step``) on the real batchers, over random
windows shaped like the shards (or real shards with ``--index``/``--stats``), and reports the share
of each step spent waiting for data (goal <= 5 %). Usage:

    python bench/train_step.py                         # default + paper presets, CPU at 1 and 2 threads
    python bench/train_step.py --presets default --threads 1 --steps 20
    python bench/train_step.py --index data/shards/index.parquet --stats data/shards/stats.npz
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from reslgan.train import resolve_config
from reslgan.train.data import GanBatches, RefineBatches, WindowSet, load_window_set, target_styles
from reslgan.train.gan import GanTrainer
from reslgan.train.models import RefineConfig, RefineNet
from reslgan.train.refine import refine_step

STYLES = ("neutral", "tired", "zombie", "old")


def random_windows(n: int, window: int, device: torch.device, seed: int = 0) -> WindowSet:
    """Normalised-looking random windows with a style column (neutral plus three target styles)."""
    rng = np.random.default_rng(seed)
    x = torch.from_numpy(rng.standard_normal((n, window, 66), dtype=np.float32)).to(device)
    styles = np.array([STYLES[i % len(STYLES)] for i in range(n)])
    contacts = torch.from_numpy((rng.random((n, window, 4)) < 0.5).astype(np.float32)).to(device)
    return WindowSet(x, styles, np.zeros(66, np.float32), np.ones(66, np.float32), contacts)


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize()


def bench_gan(cfg: dict, data: WindowSet, device: torch.device, steps: int, warmup: int) -> tuple[float, ...]:
    """(wall ms per step, process CPU ms per step, data-wait share) of GAN steps."""
    gc = cfg["gan"]
    rc = cfg["refine"]
    targets, _ = target_styles(data.styles, "neutral", 1)
    refine = RefineNet(RefineConfig(channels=tuple(rc["channels"]), kernel=rc["kernel"], pool=rc["pool"],
                                    upsample=rc["upsample"]))  # fmt: skip
    trainer = GanTrainer(cfg, len(targets), refine, data.mean, data.std, device)
    batches = GanBatches(data, "neutral", targets, int(gc["batch_size"]), int(gc["d_steps"]), seed=0,
                         pairing=gc["pairing"], pairing_k=int(gc["pairing_k"]))  # fmt: skip
    wait = total = cpu = 0.0
    for step in range(warmup + steps):
        t0, c0 = time.perf_counter(), time.process_time()
        b = batches.batch(step)
        t1 = time.perf_counter()
        trainer.step(b)
        _sync(device)
        t2 = time.perf_counter()
        if step >= warmup:
            wait, total, cpu = wait + (t1 - t0), total + (t2 - t0), cpu + (time.process_time() - c0)
    return 1000 * total / steps, 1000 * cpu / steps, wait / total


def bench_refine(cfg: dict, data: WindowSet, device: torch.device, steps: int, warmup: int) -> tuple[float, ...]:
    rc = cfg["refine"]
    model = RefineNet(RefineConfig(channels=tuple(rc["channels"]), kernel=rc["kernel"], pool=rc["pool"],
                                   dropout=rc["dropout"], upsample=rc["upsample"])).to(device)  # fmt: skip
    opt = torch.optim.Adam(model.parameters(), lr=float(rc["lr"]))
    batches = RefineBatches(data, int(rc["batch_size"]), seed=0)
    wait = total = cpu = 0.0
    for step in range(warmup + steps):
        t0, c0 = time.perf_counter(), time.process_time()
        _, x = batches.batch(step)
        t1 = time.perf_counter()
        refine_step(model, opt, x)
        _sync(device)
        t2 = time.perf_counter()
        if step >= warmup:
            wait, total, cpu = wait + (t1 - t0), total + (t2 - t0), cpu + (time.process_time() - c0)
    return 1000 * total / steps, 1000 * cpu / steps, wait / total


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--presets", nargs="+", default=["default", "paper"])
    ap.add_argument("--threads", nargs="+", type=int, default=[1, 2], help="CPU intra-op thread counts")
    ap.add_argument("--devices", nargs="+", default=None, help="default: cpu, plus cuda when available")
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--warmup", type=int, default=2)
    ap.add_argument("--windows", type=int, default=2048, help="random windows (ignored with --index)")
    ap.add_argument("--window", type=int, default=120)
    ap.add_argument("--index", default=None, help="shard index.parquet to draw real batches from")
    ap.add_argument("--stats", default=None)
    args = ap.parse_args()
    devices = args.devices or (["cpu", "cuda"] if torch.cuda.is_available() else ["cpu"])

    print(f"torch {torch.__version__}; {args.steps} timed steps after {args.warmup} warm-up")
    print("wall = elapsed ms per step; cpu = process CPU ms per step (at 1 thread on a busy machine, cpu is the\n"
          "step's cost on an idle core); wait = share of wall time spent drawing the batch")
    print(f"{'preset':8s} {'device':6s} {'thr':>3s} {'batch':>5s} {'GAN wall':>9s} {'cpu':>7s} {'wait':>6s} "
          f"{'R wall':>7s} {'cpu':>6s} {'wait':>6s}")  # fmt: skip
    for dev_name in devices:
        device = torch.device(dev_name)
        if args.index:
            data = load_window_set(args.index, args.stats, "train", device)
        else:
            data = random_windows(args.windows, args.window, device)
        for preset in args.presets:
            cfg = resolve_config({"preset": preset})
            for threads in args.threads if device.type == "cpu" else [torch.get_num_threads()]:
                torch.set_num_threads(threads)
                torch.manual_seed(0)
                g_ms, g_cpu, g_wait = bench_gan(cfg, data, device, args.steps, args.warmup)
                r_ms, r_cpu, r_wait = bench_refine(cfg, data, device, args.steps, args.warmup)
                print(f"{preset:8s} {dev_name:6s} {threads:3d} {cfg['gan']['batch_size']:5d} {g_ms:9.1f} {g_cpu:7.1f} "
                      f"{100 * g_wait:5.2f}% {r_ms:7.1f} {r_cpu:6.1f} {100 * r_wait:5.2f}%", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
