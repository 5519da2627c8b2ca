"""Frames per second of stylization (G + R + decode + IK) versus the Gram-matrix baseline, on one clip.

Goals: the network path at >= 200x real time at 60 fps on 2 CPU cores (>= 12,000 frames/s), >= 100x
faster than the Gram optimisation on the same clip, and whole files (read -> retarget -> G -> R -> IK ->
foot fix -> IK -> write) of a batch of 50 real clips at >= 500x real time on 2 cores (``--batch``: the
batch command's throughput with 1 and 2 worker processes, printed beside the single-file figure).
Stages are timed separately (best and median of ``--repeat`` runs after a warm-up; frames/s from the best)
at each ``--threads`` setting; the load average is printed because on a shared 2-core box OpenMP threads
that spin while waiting can slow batch-1 LSTMs by 10x. Without ``--model`` an untrained model of the
``--preset`` layer sizes is built and saved/loaded through the real model-file format (speed depends on the
layer sizes, not the weights).

    python bench/stylize.py                                   # default preset, CMU 12_01, 1 and 2 threads
    python bench/stylize.py --model results/models/gan_full.pt --clip some.bvh --threads 2
    python bench/stylize.py --preset paper --gram-iterations 300
    python bench/stylize.py --model results/models/gan_full.pt --batch 50 --threads 1
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from reslgan import baselines, batch, bvh, features, stylize
from reslgan.kinematics import positions_to_motion
from reslgan.models import (
    Generator,
    GeneratorConfig,
    RefineConfig,
    RefineNet,
    load_trained,
    refine_windowed,
    save_trained,
)

REPO = Path(__file__).resolve().parents[1]
DEFAULT_CLIP = REPO.parent / "shared" / "mocap" / "cmu" / "mb2010" / "12_01.bvh"
FPS = 60.0


def build_model(preset: str, feats: np.ndarray, styles: list[str], path: Path):
    """An untrained model with the preset's layer sizes, through save_trained / load_trained."""
    from reslgan.train import resolve_config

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
    save_trained(path, Generator(len(styles), gen_cfg), RefineNet(ref_cfg), meta)
    return load_trained(path)


def load_clip(path: Path | None) -> tuple[np.ndarray, str, Path | None]:
    if path is not None and Path(path).is_file():
        target, _ = stylize.read_input(path, FPS)
        return target.positions, str(path), Path(path)
    from reslgan import retarget, synthetic

    motion = retarget.drop_tpose_frame(synthetic.generate_clip("neutral", "walk", seed=0, seconds=8.0))
    return retarget.retarget(motion, fps=FPS).positions, "synthetic neutral walk (8 s)", None


def timed(fn, repeat: int) -> tuple[tuple[float, float], object]:
    """(best, median) seconds of ``repeat`` calls after one warm-up call, and the last result.

    The best run is the figure to compare: on a busy machine the median mostly measures other processes.
    """
    result = fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return (min(times), statistics.median(times)), result


def bench(
    model,
    positions: np.ndarray,
    style: str,
    repeat: int,
    gram_iterations: int,
    gram_repeat: int,
    out_dir: Path,
    clip_path: Path | None = None,
) -> dict:
    n = len(positions)
    feats = features.encode(positions, FPS)
    start = features.root_start(positions, FPS)
    x = torch.as_tensor((feats.astype(np.float32) - model.mean) / model.std)
    sid = torch.tensor([model.style_id(style)])
    r = {}
    with torch.no_grad():
        r["encode"], _ = timed(lambda: features.encode(positions, FPS), repeat)
        r["G"], m = timed(lambda: model.generator(x[None], sid)[0], repeat)
        r["R"], _ = timed(lambda: refine_windowed(model.refine, m, model.refine_window, model.refine_hop), repeat)
    styled = model.stylize(feats, style)
    r["decode"], raw = timed(lambda: features.decode(styled, FPS, start), repeat)
    r["IK"], motion = timed(lambda: positions_to_motion(raw, FPS), repeat)
    # What stylize_file does between retargeting and writing: encode, G, R, decode, IK onto CANONICAL, Motion.
    r["network path"], _ = timed(lambda: stylize.stylize_clip(model, positions, FPS, style).motion(FPS), repeat)
    r["BVH write"], _ = timed(lambda: bvh.write(motion, out_dir / "bench.bvh"), repeat)
    if clip_path is not None:  # the whole command: read, retarget, the network path, report figures, write
        r["stylize_file (whole)"], _ = timed(
            lambda: stylize.stylize_file("<loaded>", style, clip_path, out_dir / "f.bvh", model=model, threads=None),
            max(3, repeat // 3),
        )
    exemplar = [feats[::-1].copy()]  # any other clip works for timing: the reversed content

    def gram() -> np.ndarray:
        out = baselines.gram_stylize(model.refine, model.mean, model.std, feats, exemplar, FPS,
                                     iterations=gram_iterations)  # fmt: skip
        return positions_to_motion(features.decode(out, FPS, start), FPS)

    r["Gram baseline"], _ = timed(gram, gram_repeat)
    return {k: (best, median, n / best) for k, (best, median) in r.items()}


def batch_clips(n: int) -> list[Path]:
    """The first ``n`` real Bandai-2 neutral clips (walks, turns, runs) of ../shared/mocap, by name."""
    folder = REPO.parent / "shared" / "mocap" / "styled" / "bandai2"
    return sorted(folder.glob("dataset-2_*_normal_*.bvh"))[:n]


def bench_batch(model_path: Path, style: str, n: int, out_dir: Path) -> list[tuple[int, float, int]]:
    """(jobs, seconds, frames written) of ``stylize_batch`` over ``n`` real clips, for 1 and 2 worker processes."""
    clips = batch_clips(n)
    if not clips:
        return []
    rows = []
    for jobs in (1, 2):
        t0 = time.perf_counter()
        result = batch.stylize_batch(model_path, [style], clips, out_dir / f"batch{jobs}", progress=False, jobs=jobs)
        rows.append((jobs, time.perf_counter() - t0, result.frames))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--model", type=Path, help="trained GAN model file (default: an untrained --preset model)")
    parser.add_argument("--preset", default="default", choices=("default", "paper", "ci"))
    parser.add_argument("--clip", type=Path, default=DEFAULT_CLIP, help="BVH to stylise (default CMU 12_01)")
    parser.add_argument("--style", help="target style (default: the model's first)")
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--gram-iterations", type=int, default=300, help="Adam iterations (baselines default 300)")
    parser.add_argument("--gram-repeat", type=int, default=2, help="timed Gram runs after a warm-up run")
    parser.add_argument("--batch", type=int, default=0, help="also time the batch command on N real clips")
    args = parser.parse_args()

    positions, clip_name, clip_path = load_clip(args.clip)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        if args.model:
            model, what = load_trained(args.model), str(args.model)
        else:
            model = build_model(args.preset, features.encode(positions, FPS), ["tired", "old"], tmp / "m.pt")
            what = f"untrained {args.preset!r} preset"
        style = args.style or model.styles[0]
        g, rc = model.generator.config, model.refine.config
        print(f"clip: {clip_name}: {len(positions)} frames at {FPS:g} fps ({len(positions) / FPS:.1f} s)")
        print(f"model: {what}: G enc {g.enc_hidden}/hidden {g.hidden}/transfer {g.transfer_layers}, "
              f"R channels {list(rc.channels)}, refine window {model.refine_window}/{model.refine_hop}, "
              f"style {style!r}")  # fmt: skip
        print(f"torch {torch.__version__}, {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}")
        for threads in args.threads:
            torch.set_num_threads(threads)
            res = bench(model, positions, style, args.repeat, args.gram_iterations, args.gram_repeat, tmp, clip_path)
            net_fps, gram_fps = res["network path"][2], res["Gram baseline"][2]
            print(f"\ntorch.get_num_threads() = {torch.get_num_threads()} "
                  f"(load average now {os.getloadavg()[0]:.2f})")  # fmt: skip
            print(f"  {'stage':<32}{'best ms':>10}{'median ms':>11}{'frames/s':>12}{'x real time':>13}")
            for name, (best, median, fps) in res.items():
                label = f"{name} ({args.gram_iterations} it)" if name == "Gram baseline" else name
                print(f"  {label:<32}{best * 1000:>10.2f}{median * 1000:>11.2f}{fps:>12,.0f}{fps / FPS:>13,.0f}")
            print(f"  network path (G+R+decode+IK): {net_fps:,.0f} frames/s = {net_fps / FPS:,.0f}x real time "
                  f"(goal >= 12,000 frames/s = 200x) {'OK' if net_fps >= 12000 else 'BELOW GOAL'}")  # fmt: skip
            print(f"  network path vs Gram baseline: {net_fps / gram_fps:,.0f}x faster "
                  f"(goal >= 100x) {'OK' if net_fps / gram_fps >= 100 else 'BELOW GOAL'}")  # fmt: skip
            if "stylize_file (whole)" in res:
                whole = res["stylize_file (whole)"][2]
                print(f"  single file, whole (read ... write): {whole:,.0f} frames/s = {whole / FPS:,.0f}x real time")
        if args.batch:
            model_path = args.model or tmp / "m.pt"
            rows = bench_batch(model_path, style, args.batch, tmp)
            if not rows:
                print("\nbatch: no real clips in ../shared/mocap/styled/bandai2 (skipped)")
            for jobs, seconds, frames in rows:
                x = frames / FPS / seconds
                print(f"\nbatch of {args.batch} real clips, {jobs} worker process(es): {frames} frames in "
                      f"{seconds:.2f} s = {x:,.0f}x real time (goal >= 500x on 2 cores) "
                      f"{'OK' if x >= 500 else 'BELOW GOAL'}")


if __name__ == "__main__":
    main()
