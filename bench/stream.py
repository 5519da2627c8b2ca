"""Per-tick compute time of streaming stylization (``reslgan.inference.streaming``), one character and a crowd,
1 thread.

Goals (docs/benchmarks.md; default preset, after 60 warm-up frames): p99 <= 1 ms per frame for one character and
<= 4 ms per tick for 16 characters streamed together (``CrowdStreamer``), all starting on the same frame (the
worst case: their refine windows fall due together); streaming equal to offline to 1e-4 m. Pushes every frame
of a clip (CMU 12_01 by default) and times each push. Without ``--model`` an untrained model of the default
preset's sizes is used (needs torch to build; speed depends on the layer sizes, not the weights).

    python bench/stream.py                                    # untrained default preset, 12_01, 1 and 16
    python bench/stream.py --model results/models/gan_full.npz --style tired --crowd 1 16
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one BLAS thread, before numpy loads
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from stylize import DEFAULT_CLIP, FPS, build_model, load_clip  # noqa: E402  (bench/stylize.py)

from reslgan.data import features  # noqa: E402
from reslgan.inference import stylize  # noqa: E402
from reslgan.inference.options import StylizeOptions  # noqa: E402
from reslgan.inference.streaming import CrowdStreamer  # noqa: E402

WARMUP = 60


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--model", type=Path, help="trained GAN model file (default: an untrained default model)")
    parser.add_argument("--clip", type=Path, default=DEFAULT_CLIP, help="BVH to stream (default CMU 12_01)")
    parser.add_argument("--style", help="target style (default: the model's first)")
    parser.add_argument("--window", type=int, default=16, help="refine window of the stream (frames)")
    parser.add_argument("--crowd", type=int, nargs="+", default=[1, 16], help="characters streamed together")
    parser.add_argument("--repeat", type=int, default=2, help="passes over the clip")
    args = parser.parse_args()
    positions, clip_name, _ = load_clip(args.clip)
    with tempfile.TemporaryDirectory() as tmp:
        if args.model:
            model = stylize.load_model(args.model)
        else:
            model = build_model("default", features.encode(positions, FPS), ["tired", "old"], Path(tmp) / "m.npz")
        style = args.style or model.styles[0]
        print(f"clip: {clip_name}: {len(positions)} frames at {FPS:g} fps; model {args.model or 'untrained default'}, "
              f"style {style!r}; numpy {np.__version__}, 1 thread, load average {os.getloadavg()[0]:.2f}")
        model.refine_window, model.refine_hop = args.window, max(1, args.window // 2)
        streamed_like = StylizeOptions(fix_feet=False, posture="keep")  # what a stream does
        offline = stylize.stylize_clip(model, positions, FPS, style, streamed_like).final
        for n in args.crowd:
            styles = [model.styles[k % len(model.styles)] for k in range(n)]
            styles[0] = style
            times: list[float] = []
            cpu: list[float] = []  # this thread's CPU time: what a shared machine's other load does not inflate
            for _ in range(args.repeat):
                stream = CrowdStreamer(model, styles, refine_window=args.window)
                out: list[list] = [[] for _ in range(n)]
                for k, frame in enumerate(positions):
                    frames = np.broadcast_to(frame, (n, *frame.shape))
                    t0, c0 = time.perf_counter(), time.thread_time()
                    got = stream.push(frames)
                    if k >= WARMUP:
                        times.append(time.perf_counter() - t0)
                        cpu.append(time.thread_time() - c0)
                    for c in range(n):
                        out[c] += got[c]
                for c, rest in enumerate(stream.flush()):
                    out[c] += rest
            gap = np.abs(np.stack([f.positions for f in out[0]]) - offline).max()
            ms = np.array(times) * 1e3
            p50, p99 = np.percentile(ms, 50), np.percentile(ms, 99)
            goal = 1.0 if n == 1 else 4.0 if n <= 16 else float("inf")
            print(f"{n} character(s): latency {stream.latency} frames = {stream.latency / FPS * 1000:.0f} ms "
                  f"(refine window {stream.window}, hop {stream.hop}); max distance to offline with that window: "
                  f"{gap * 1000:.4f} mm")  # fmt: skip
            print(f"  per tick: p50 {p50:.3f} ms, p99 {p99:.3f} ms, max {ms.max():.3f} ms over {len(ms)} pushes "
                  f"(goal p99 <= {goal:g} ms) {'OK' if p99 <= goal else 'ABOVE GOAL'}; load average "
                  f"{os.getloadavg()[0]:.2f}")  # fmt: skip
            c50, c99 = np.percentile(np.array(cpu) * 1e3, [50, 99])
            print(f"  per tick, CPU time of this thread: p50 {c50:.3f} ms, p99 {c99:.3f} ms")


if __name__ == "__main__":
    main()
