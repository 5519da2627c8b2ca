"""Stylization speed on numpy (``reslgan.inference``): the stages of one clip, whole processes, and batches.

Goals: a single ``reslgan stylize`` of a ~10-s clip as a whole process (start to written BVH, best
of 3) <= 0.6 s; ``--batch 50`` (one ``reslgan stylize`` process over 50 real clips, 2 worker processes,
process start and model load included) >= 500x real time. Stages are timed in-process (best and median of
``--repeat`` runs after a warm-up; frames/s from the best). The load average is printed: on a shared 2-core
box the figures are only as good as the machine is idle. Without ``--model`` an untrained model of the
``--preset`` layer sizes is built (needs torch) and written as a real model file (speed depends on the layer
sizes, not the weights).

    python bench/stylize.py                                   # default preset, CMU 12_01
    python bench/stylize.py --model results/models/gan_full.npz --clip some.bvh
    python bench/stylize.py --model results/models/gan_full.npz --batch 50
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from reslgan.data import features
from reslgan.inference import stylize
from reslgan.mocap import bvh
from reslgan.mocap.kinematics import positions_to_motion

REPO = Path(__file__).resolve().parents[1]
DEFAULT_CLIP = REPO.parent / "shared" / "mocap" / "cmu" / "mb2010" / "12_01.bvh"
FPS = 60.0


def build_model(preset: str, feats: np.ndarray, styles: list[str], path: Path):
    """An untrained model with the preset's layer sizes, written by ``save_trained`` and read back (needs torch)."""
    import torch

    from reslgan.train import resolve_config
    from reslgan.train.models import Generator, GeneratorConfig, RefineConfig, RefineNet, save_trained

    cfg = resolve_config({"preset": preset})
    gen_cfg = GeneratorConfig(**cfg["generator"])
    rc = cfg["refine"]
    ref_cfg = RefineConfig(channels=tuple(rc["channels"]), kernel=rc["kernel"], pool=rc["pool"], dropout=rc["dropout"],
                           upsample=rc["upsample"])  # fmt: skip
    torch.manual_seed(0)
    meta = {"styles": styles, "neutral": "neutral", "mean": feats.mean(0).tolist(),
            "std": np.maximum(feats.std(0), 1e-3).tolist(), "generator_config": gen_cfg.to_dict(),
            "refine_config": ref_cfg.to_dict(), "variant": "full", "fps": FPS, "refine_window": 120,
            "refine_hop": 60, "refine_mode": cfg["inference"]["refine_mode"],
            "smooth_sigma_frames": cfg["inference"]["smooth_sigma_frames"]}  # fmt: skip
    save_trained(path, Generator(len(styles), gen_cfg).eval(), RefineNet(ref_cfg).eval(), meta)
    return stylize.load_model(path)


def load_clip(path: Path | None) -> tuple[np.ndarray, str, Path | None]:
    if path is not None and Path(path).is_file():
        target, _ = stylize.read_input(path, FPS)
        return target.positions, str(path), Path(path)
    from reslgan.data import synthetic
    from reslgan.mocap import retarget

    motion = retarget.drop_tpose_frame(synthetic.generate_clip("neutral", "walk", seed=0, seconds=8.0))
    return retarget.retarget(motion, fps=FPS).positions, "synthetic neutral walk (8 s)", None


def timed(fn, repeat: int) -> tuple[tuple[float, float], object]:
    """(best, median) seconds of ``repeat`` calls after one warm-up call, and the last result."""
    result = fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return (min(times), statistics.median(times)), result


def bench(model, positions: np.ndarray, style: str, repeat: int, out_dir: Path, clip_path: Path | None) -> dict:
    n = len(positions)
    feats = features.encode(positions, FPS)
    start = features.root_start(positions, FPS)
    x = model.normalise(feats)[None]
    sid = np.array([model.style_id(style)])
    r = {}
    r["encode"], _ = timed(lambda: features.encode(positions, FPS), repeat)
    r["G"], m = timed(lambda: model.generator(x, sid)[0], repeat)
    r["R (windows)"], _ = timed(lambda: model.refine_windowed([m[0]]), repeat)
    styled = model.stylize(feats, style)
    r["decode"], raw = timed(lambda: features.decode(styled, FPS, start), repeat)
    r["IK"], motion = timed(lambda: positions_to_motion(raw, FPS), repeat)
    r["network path + IK + foot fix"], _ = timed(lambda: stylize.stylize_clip(model, positions, FPS, style), repeat)
    r["BVH write"], _ = timed(lambda: bvh.write(motion, out_dir / "bench.bvh"), repeat)
    if clip_path is not None:
        r["stylize_file (in-process)"], _ = timed(
            lambda: stylize.stylize_file("<loaded>", style, clip_path, out_dir / "f.bvh", model=model),
            max(3, repeat // 3))  # fmt: skip
    return {k: (best, median, n / best) for k, (best, median) in r.items()}


def batch_clips(n: int) -> list[Path]:
    """The first ``n`` real Bandai-2 neutral clips (walks, turns, runs) of ../shared/mocap, by name."""
    folder = REPO.parent / "shared" / "mocap" / "styled" / "bandai2"
    return sorted(folder.glob("dataset-2_*_normal_*.bvh"))[:n]


def process(args: list[str]) -> float:
    """Wall seconds of one ``reslgan`` command as a fresh process (interpreter start and imports included)."""
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "reslgan", *args], capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(REPO)})  # fmt: skip
    if proc.returncode:
        raise SystemExit(f"reslgan {' '.join(args)} failed:\n{proc.stderr}")
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--model", type=Path, help="trained GAN model file (default: an untrained --preset model)")
    parser.add_argument("--preset", default="default", choices=("default", "paper", "ci"))
    parser.add_argument("--clip", type=Path, default=DEFAULT_CLIP, help="BVH to stylise (default CMU 12_01)")
    parser.add_argument("--style", help="target style (default: the model's first)")
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--batch", type=int, default=0, help="also time one process over N real clips (2 jobs)")
    args = parser.parse_args()

    positions, clip_name, clip_path = load_clip(args.clip)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        model_path = args.model or tmp / "m.npz"
        if args.model:
            model, what = stylize.load_model(args.model), str(args.model)
        else:
            model = build_model(args.preset, features.encode(positions, FPS), ["tired", "old"], model_path)
            what = f"untrained {args.preset!r} preset"
        style = args.style or model.styles[0]
        g = model.record.generator_config
        print(f"clip: {clip_name}: {len(positions)} frames at {FPS:g} fps ({len(positions) / FPS:.1f} s)")
        print(f"model: {what}: G enc {g['enc_hidden']}/hidden {g['hidden']}/transfer {g['transfer_layers']}, "
              f"R channels {model.record.refine_config['channels']}, refine {model.refine_mode} window "
              f"{model.refine_window}/{model.refine_hop}, style {style!r}")  # fmt: skip
        print(f"numpy {np.__version__}, {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}")
        res = bench(model, positions, style, args.repeat, tmp, clip_path)
        print(f"  {'stage':<34}{'best ms':>10}{'median ms':>11}{'frames/s':>12}{'x real time':>13}")
        for name, (best, median, fps) in res.items():
            print(f"  {name:<34}{best * 1000:>10.2f}{median * 1000:>11.2f}{fps:>12,.0f}{fps / FPS:>13,.0f}")
        if clip_path is not None:
            whole = min(process(["stylize", "--model", str(model_path), "--style", style, str(clip_path), "-o",
                                 str(tmp / "p.bvh")]) for _ in range(3))  # fmt: skip
            print(f"\nreslgan stylize, one {len(positions) / FPS:.1f}-s clip, whole process (best of 3): {whole:.2f} s "
                  f"(goal <= 0.6 s for 10 s) {'OK' if whole <= 0.6 else 'ABOVE GOAL'}; load average "
                  f"{os.getloadavg()[0]:.2f}")  # fmt: skip
        if args.batch:
            clips = batch_clips(args.batch)
            if not clips:
                print("\nbatch: no real clips in ../shared/mocap/styled/bandai2 (skipped)")
                return
            seconds = process(["stylize", "--model", str(model_path), "--style", style, "-j", "2", "-o",
                               str(tmp / "batch"), *map(str, clips)])  # fmt: skip
            frames = sum(bvh.read(p).n_frames for p in (tmp / "batch" / style).glob("*.bvh"))
            x = frames / FPS / seconds
            print(f"\nbatch: one reslgan stylize process over {len(clips)} real clips, 2 workers: {frames} frames in "
                  f"{seconds:.2f} s = {x:,.0f}x real time (goal >= 500x on 2 cores) "
                  f"{'OK' if x >= 500 else 'BELOW GOAL'}; load average {os.getloadavg()[0]:.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
