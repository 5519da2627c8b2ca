"""Shard storage: size and read speed of uncompressed vs compressed HDF5 windows (prints figures).

Run: .venv/bin/python bench/shards.py [INDEX.parquet]  (default: data/shared/shards/index.parquet,
made by `snakemake -j2 --until shards --configfile config/shared.yaml`). Training reads every window
each epoch, so read time is what matters; the question is whether compression pays for itself.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

from reslgan.data.shards import load_windows


def _write(path: Path, windows: np.ndarray, **options) -> float:
    start = time.perf_counter()
    with h5py.File(path, "w") as fh:
        fh.create_dataset("windows", data=windows, chunks=(1, *windows.shape[1:]), **options)
    return time.perf_counter() - start


def _read(path: Path, repeats: int = 3) -> float:
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        with h5py.File(path, "r") as fh:
            fh["windows"][()]
        best = min(best, time.perf_counter() - start)
    return best


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("index", nargs="?", default="data/shared/shards/index.parquet", help="a shard index.parquet")
    index = Path(parser.parse_args().index)
    if not index.is_file():
        print(f"no shard index at {index}: run `snakemake -j2 --until shards --configfile config/shared.yaml` first")
        return 1
    windows, _ = load_windows(index)
    mb = windows.nbytes / 1e6
    print(f"{len(windows)} windows {windows.shape[1:]} float32 = {mb:.1f} MB in memory")
    print(f"{'storage':<14}{'file MB':>9}{'ratio':>7}{'write s':>9}{'read s':>8}{'read MB/s':>11}")
    with tempfile.TemporaryDirectory() as tmp:
        gzip = {"compression": "gzip", "compression_opts": 4}
        variants = [("none", {}), ("lzf", {"compression": "lzf"}), ("gzip-4", gzip),
                    ("gzip-4+shuf", {**gzip, "shuffle": True})]
        for name, options in variants:
            path = Path(tmp) / f"{name}.h5"
            write_s = _write(path, windows, **options)
            read_s = _read(path)
            size = path.stat().st_size / 1e6
            print(f"{name:<14}{size:>9.1f}{mb / size:>7.2f}{write_s:>9.2f}{read_s:>8.3f}{mb / read_s:>11.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
