"""Per-frame compute time of streaming stylization (``reslgan.streaming.Streamer``) on one thread.

Goal: p99 <= 1 ms per pushed frame (one thread). Pushes every frame of a clip (CMU 12_01 by default) through
a Streamer and times each ``push``; prints p50 / p99 / max, the latency in frames and seconds, and how far the
stream is from the offline stylisation with the same refine window. Without ``--model`` an untrained model of
the default preset's sizes is used (speed depends on the layer sizes, not the weights).

    python bench/stream.py                                    # untrained default preset, 12_01
    python bench/stream.py --model results/models/gan_full.npz --style tired --window 16
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from stylize import DEFAULT_CLIP, FPS, build_model, load_clip  # noqa: E402  (bench/stylize.py)

from reslgan import features, stylize  # noqa: E402
from reslgan.streaming import Streamer  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--model", type=Path, help="trained GAN model file (default: an untrained default model)")
    parser.add_argument("--clip", type=Path, default=DEFAULT_CLIP, help="BVH to stream (default CMU 12_01)")
    parser.add_argument("--style", help="target style (default: the model's first)")
    parser.add_argument("--window", type=int, default=16, help="refine window of the stream (frames)")
    parser.add_argument("--repeat", type=int, default=3, help="passes over the clip (the first is a warm-up)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    positions, clip_name, _ = load_clip(args.clip)
    with tempfile.TemporaryDirectory() as tmp:
        if args.model:
            model = stylize.load_model(args.model)
        else:
            model = build_model("default", features.encode(positions, FPS), ["tired", "old"], Path(tmp) / "m.pt")
        style = args.style or model.styles[0]
        times: list[float] = []
        for k in range(args.repeat):
            stream = Streamer(model, style, refine_window=args.window)
            out = []
            for frame in positions:
                t0 = time.perf_counter()
                out += stream.push(frame)
                if k:
                    times.append(time.perf_counter() - t0)
            out += stream.flush()
        model.refine_window, model.refine_hop = stream.window, stream.hop
        offline = stylize.stylize_clip(model, positions, FPS, style, fix_feet=False).final
        gap = np.abs(np.stack([f.positions for f in out]) - offline).max()
    ms = np.array(times) * 1e3
    p50, p99 = np.percentile(ms, 50), np.percentile(ms, 99)
    print(f"clip: {clip_name}: {len(positions)} frames at {FPS:g} fps; model {args.model or 'untrained default'}, "
          f"style {style!r}; torch {torch.__version__}, 1 thread, load average {os.getloadavg()[0]:.2f}")
    print(f"latency: {stream.latency} frames = {stream.latency / FPS * 1000:.0f} ms (refine window {stream.window}, "
          f"hop {stream.hop}); max distance to offline with that window: {gap * 1000:.4f} mm")
    print(f"per pushed frame: p50 {p50:.3f} ms, p99 {p99:.3f} ms, max {ms.max():.3f} ms over {len(ms)} pushes "
          f"(goal p99 <= 1 ms) {'OK' if p99 <= 1.0 else 'ABOVE GOAL'}")


if __name__ == "__main__":
    main()
