"""Benchmark ``reslgan.mocap.bvh`` on the shared mocap set: against ``np.fromstring`` on the same bytes, and bvhio.

Run: ``.venv/bin/python bench/parse.py [--limit N] [--reps R]``. Every figure is the sum over files of
each file's best of R runs (the sandbox shares its 2 cores, so best-of filters out other processes);
the compared calls are interleaved file by file so background load hits both sides alike.

1. ``reslgan.mocap.bvh.parse`` (bytes in memory) and ``reslgan.mocap.bvh.read`` (from the page cache) over every
   file, against ``np.fromstring(motion_block, sep=" ")`` on the same files' motion blocks (goal >= 0.6x).
2. ``reslgan.mocap.bvh.read`` against ``bvhio.readAsBvh`` on a subset spread across folders (goal: >= 6x faster).
3. Ours read + FK + retarget + features against ``bvhio.readAsHierarchy`` on that subset (goal >= 20x).
4. ``reslgan.mocap.bvh.dumps`` output speed.
5. The ``reslgan.mocap.rotations`` kernels kept in numpy, against the fastest scipy ``Rotation`` call that does
   the same, at the retarget path's shapes (600 frames, 22 joints): the reason they are not scipy.
"""

from __future__ import annotations

import argparse
import csv
import re
import sys
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from reslgan.mocap import bvh  # noqa: E402

CANDIDATES = (Path("/work/shared/mocap"), REPO.parent / "shared" / "mocap")
_FRAME_TIME = re.compile(rb"^[ \t]*Frame\s+Time[^\n]*\n", re.MULTILINE)


def find_shared() -> Path | None:
    for path in CANDIDATES:
        if (path / "MANIFEST.tsv").is_file():
            return path
    return None


def timed(items: list, funcs: dict[str, Callable], reps: int) -> dict[str, float]:
    """Sum over items of each function's best-of-``reps`` time, calls interleaved item by item.

    Each function gets its own header cache, emptied at the start of every pass, so what one
    function parsed never speeds up another, and a repeat of a file does not find its own header
    cached: a file only gains from the cache when an earlier file of the same pass had its header,
    as in one real pass over a data set. Names ending in "(no header cache)" get an empty one each call.
    """
    real_cache = bvh._HIERARCHY_CACHE
    best = {name: np.full(len(items), np.inf) for name in funcs}
    try:
        for _ in range(reps):
            caches = {name: {} for name in funcs}
            for k, item in enumerate(items):
                for name, fn in funcs.items():
                    if name.endswith("(no header cache)"):
                        caches[name].clear()
                    bvh._HIERARCHY_CACHE = caches[name]
                    start = time.perf_counter()
                    fn(item)
                    best[name][k] = min(best[name][k], time.perf_counter() - start)
    finally:
        bvh._HIERARCHY_CACHE = real_cache
    return {name: float(v.sum()) for name, v in best.items()}


def spread_subset(relpaths: list[str], n: int) -> list[str]:
    """``n`` files taken round-robin across folders, evenly spaced within each folder."""
    groups: dict[str, list[str]] = defaultdict(list)
    for rel in sorted(relpaths):
        groups[str(Path(rel).parent)].append(rel)
    picks: dict[str, list[str]] = {}
    share = {g: 0 for g in groups}
    left = min(n, len(relpaths))
    while left:
        for g in sorted(groups):
            if left and share[g] < len(groups[g]):
                share[g] += 1
                left -= 1
    for g, k in share.items():
        files = groups[g]
        picks[g] = [files[int(i)] for i in np.linspace(0, len(files) - 1, k).round()] if k else []
    return [f for g in sorted(picks) for f in picks[g]]


def pipelines() -> dict[str, Callable[[Path], object]]:
    """Ours read + FK (+ retarget + features), or as much of it as exists (other modules are optional)."""
    try:
        from reslgan.mocap.kinematics import motion_positions
    except ImportError as exc:
        print(f"  (reslgan.mocap.kinematics not importable: {exc}; section 3 times parse only)")
        return {"ours read only (NO FK/features yet)": bvh.read}
    out = {"ours read+FK (whole skeleton)": lambda path: motion_positions(bvh.read(path))}
    try:
        from reslgan.data.features import encode
        from reslgan.mocap.retarget import retarget
    except ImportError as exc:
        print(f"  (reslgan.mocap.retarget/features not importable: {exc}; no features line)")
        return out

    def features(path: Path) -> object:
        target = retarget(bvh.read(path))  # FK of the mapped joints, IK + FK onto CANONICAL at 60 fps
        return encode(target.positions, target.fps)

    out["ours read+retarget(FK,IK)+features"] = features
    return out


def rotation_kernels(reps: int) -> list[tuple[str, str, str, str]]:
    """Section 5: best-of-``reps`` time of each numpy kernel and of its scipy equivalent, interleaved."""
    from scipy.spatial.transform import Rotation, Slerp

    from reslgan.mocap import rotations as rot

    rng = np.random.default_rng(0)
    t, j = 600, 22
    euler = rng.uniform(-180.0, 180.0, (t, j, 3))
    quats = rot.euler_to_quat(euler, "ZYX")
    mats = rot.quat_to_matrix(quats[:, :21])
    times = np.arange(t // 2) * 2.0 + 0.5  # fractional input frames of 300 output frames
    i0 = np.floor(times).astype(np.int64)
    alpha = (times - i0)[:, None]

    def scipy_euler() -> object:
        try:  # scipy >= 1.17 takes (T, J, 3) at once, faster than the flat (T*J, 3) call
            return Rotation.from_euler("ZYX", euler, degrees=True).as_quat()
        except ValueError:
            return Rotation.from_euler("ZYX", euler.reshape(-1, 3), degrees=True).as_quat()

    cases = {
        "quat_multiply (600, 4)": (
            lambda: rot.quat_multiply(quats[:, 1], quats[:, 2]),
            lambda: (Rotation.from_quat(quats[:, 1]) * Rotation.from_quat(quats[:, 2])).as_quat(),
        ),
        "euler_to_quat (600, 22, 3)": (lambda: rot.euler_to_quat(euler, "ZYX"), scipy_euler),
        "matrix_to_quat (600, 21, 3, 3)": (
            lambda: rot.matrix_to_quat(mats),
            lambda: Rotation.from_matrix(mats.reshape(-1, 3, 3)).as_quat(),
        ),
        "slerp (300, 22, 4)": (
            lambda: rot.slerp(quats[i0], quats[i0 + 1], alpha),
            lambda: [Slerp(np.arange(t), Rotation.from_quat(quats[:, k]))(times) for k in range(j)],
        ),
    }
    rows = []
    for name, (ours, theirs) in cases.items():
        best = [np.inf, np.inf]
        for _ in range(reps):
            for k, fn in enumerate((ours, theirs)):
                start = time.perf_counter()
                fn()
                best[k] = min(best[k], time.perf_counter() - start)
        rows.append((f"rotations.{name}", f"{best[0] * 1e3:.3f} ms", f"scipy {best[1] * 1e3:.3f} ms",
                     f"scipy {best[1] / best[0]:.1f}x slower"))  # fmt: skip
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--limit", type=int, default=40, help="files in the bvhio subset (default 40)")
    ap.add_argument("--reps", type=int, default=3, help="runs per file; the best counts (default 3)")
    ap.add_argument("--bvhio-reps", type=int, default=2, help="runs per file in the bvhio sections (default 2)")
    ap.add_argument("--all-limit", type=int, default=0, help="cap on files for section 1 (0 = all)")
    args = ap.parse_args(argv)

    shared = find_shared()
    if shared is None:
        print(f"SKIPPED sections 1-4: no shared mocap folder (looked in {', '.join(map(str, CANDIDATES))})")
        print_kernels(rotation_kernels(max(20, args.reps)))
        return 0
    with open(shared / "MANIFEST.tsv", newline="") as fh:
        rel_all = [row["relpath"] for row in csv.DictReader(fh, delimiter="\t")]
    rel_one = spread_subset(rel_all, args.all_limit) if args.all_limit else rel_all
    rows: list[tuple[str, str, str, str]] = []  # (what, files, MB/s, ratio)

    # 1. ours vs np.fromstring on the motion block of the same bytes
    datas = [(shared / rel).read_bytes() for rel in rel_one]
    blocks = [data[_FRAME_TIME.search(data).end() :] for data in datas]
    items = list(zip(rel_one, datas, blocks, strict=True))
    t = timed(items, {
        "fromstring": lambda it: np.fromstring(it[2], sep=" "),
        "parse": lambda it: bvh.parse(it[1], it[0]),
        "parse (no header cache)": lambda it: bvh.parse(it[1], it[0]),
        "read": lambda it: bvh.read(shared / it[0]),
    }, args.reps)  # fmt: skip
    mb_file = sum(map(len, datas)) / 1e6
    mb_block = sum(map(len, blocks)) / 1e6
    n1 = f"{len(datas)} ({mb_file:.1f} MB)"
    rows.append(("np.fromstring(motion block)", n1, f"{mb_block / t['fromstring']:.1f}", "1.00 (reference)"))
    for name, what in (("parse", "reslgan.mocap.bvh.parse(bytes)"),
                       ("parse (no header cache)", "  same, no header cache"),
                       ("read", "reslgan.mocap.bvh.read(path)")):  # fmt: skip
        ratio = f"{t['fromstring'] / t[name]:.2f}x  (goal >= 0.6x)"
        rows.append((what, n1, f"{mb_file / t[name]:.1f}", ratio))

    # 2 + 3. bvhio on a subset
    subset = [shared / rel for rel in spread_subset(rel_all, args.limit)]
    mb_sub = sum(path.stat().st_size for path in subset) / 1e6
    n2 = f"{len(subset)} ({mb_sub:.1f} MB)"
    try:
        import bvhio
    except ImportError as exc:
        rows.append(("bvhio comparisons", n2, "-", f"SKIPPED: bvhio not installed ({exc})"))
        bvhio = None
    if bvhio is not None:
        ours = pipelines()
        t = timed(subset, {
            "bvhio.readAsBvh": lambda path: bvhio.readAsBvh(str(path)),
            "reslgan.mocap.bvh.read": bvh.read,
            "bvhio.readAsHierarchy": lambda path: bvhio.readAsHierarchy(str(path)),
            **ours,
        }, args.bvhio_reps)  # fmt: skip
        rows.append(("bvhio.readAsBvh", n2, f"{mb_sub / t['bvhio.readAsBvh']:.1f}", "1.00 (reference)"))
        speed = f"{t['bvhio.readAsBvh'] / t['reslgan.mocap.bvh.read']:.1f}x faster (goal >= 6x)"
        rows.append(("reslgan.mocap.bvh.read", n2, f"{mb_sub / t['reslgan.mocap.bvh.read']:.1f}", speed))
        rows.append(("bvhio.readAsHierarchy", n2, f"{mb_sub / t['bvhio.readAsHierarchy']:.2f}", "1.00 (reference)"))
        for name in ours:
            speed = t["bvhio.readAsHierarchy"] / t[name]
            rows.append((name, n2, f"{mb_sub / t[name]:.1f}", f"{speed:.1f}x faster (goal >= 20x)"))

    # 4. writing
    motions = [bvh.read(path) for path in subset]
    t = timed(motions, {"dumps": bvh.dumps}, args.reps)
    mb_out = sum(len(bvh.dumps(m)) for m in motions) / 1e6
    rows.append(("reslgan.mocap.bvh.dumps", f"{len(motions)} ({mb_out:.1f} MB out)", f"{mb_out / t['dumps']:.1f}", "-"))
    kernels = rotation_kernels(max(20, args.reps))

    widths = [max(len(r[k]) for r in rows + [("what", "files", "MB/s", "ratio")]) for k in range(4)]
    print(f"shared mocap: {shared}; best of {args.reps} runs per file ({args.bvhio_reps} in the bvhio rows)")
    for r in [("what", "files", "MB/s", "ratio"), tuple("-" * w for w in widths), *rows]:
        print("  ".join(cell.ljust(w) for cell, w in zip(r, widths, strict=True)))
    print_kernels(kernels)
    return 0


def print_kernels(rows: list[tuple[str, str, str, str]]) -> None:
    """Section 5 as its own table (its columns are times, not the MB/s of sections 1-4)."""
    print("\n5. numpy kernels of reslgan.mocap.rotations vs scipy Rotation (best of runs)")
    widths = [max(len(r[k]) for r in rows) for k in range(4)]
    for r in rows:
        print("  ".join(cell.ljust(w) for cell, w in zip(r, widths, strict=True)))


if __name__ == "__main__":
    sys.exit(main())
