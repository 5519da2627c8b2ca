"""Every snapshot a GAN run kept, evaluated as a method of its own: how the style drifts over the run.

The selection (``reslgan.evaluate.snapshots``) rates a run's snapshots on the val and train walks and publishes
one; this runs the whole evaluation (the same judges, inputs and metrics as ``results/eval``) on every snapshot, on any
split, so a reader can see what the choice gained and what it could not see. Each snapshot is method
``s<step>``, beside the published model (``reslgan``) and identity. Takes a few minutes per split.

    python tools/snapshot_sweep.py results/models/gan_full.npz --split val --split test -o results/sweep
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from reslgan.evaluate.run import evaluate
from reslgan.inference.model_file import load_model_file
from reslgan.train import checkpoint as ck


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("model", type=Path, help="a GAN model file whose run kept snapshots (gan.select_every)")
    parser.add_argument("--split", action="append", help="split(s) to evaluate on (default: val and test)")
    parser.add_argument("--data", type=Path, default=Path("data/shared"), help="the data folder (shards, clips)")
    parser.add_argument("--judges", type=Path, default=Path("results/judges"))
    parser.add_argument("--refine", type=Path, default=Path("results/models/refine.pt"))
    parser.add_argument("-o", "--out", type=Path, default=Path("results/sweep"))
    args = parser.parse_args()
    record = load_model_file(args.model)[0]
    steps = [int(s) for s in record.extra.get("snapshot_steps", [])]
    if not steps:
        parser.error(f"{args.model}: its run kept no snapshots (gan.select_every 0)")
    named = {f"s{s}": ck.snapshot_path(ck.checkpoint_dir(args.model), s) for s in steps}
    rows = []
    for split in args.split or ["val", "test"]:
        cfg = {"split": split, "strengths": [1.0], "pace_table": False, "sample_gif_styles": 0,
               "methods": ["reslgan", *named, "identity"]}  # fmt: skip
        out = evaluate(args.data / "shards" / "index.parquet", args.data / "shards" / "stats.npz",
                       sorted((args.data / "clips").glob("batch_*.h5")), {"full": args.model}, args.refine,
                       args.out / split, cfg, seed=0, threads=1, judges_dir=args.judges, progress=False,
                       named=named)  # fmt: skip
        m = pd.read_parquet(out / "metrics.parquet")
        m = m[(m.group == "walk+turn") & (m.method != "real")]
        by = m.groupby("method")
        table = pd.DataFrame({"SRA": by.style_correct.mean(), "pose-only": by.style_pose_correct.mean(),
                              "skating": by.skating_ratio.mean(), "jitter x": by.jitter_ratio.mean()})  # fmt: skip
        per_style = m.pivot_table(index="method", columns="style", values="style_correct", aggfunc="mean")
        table = table.join(per_style).round(3).assign(split=split).reindex(cfg["methods"])  # steps in order
        rows.append(table)
        print(f"\n{split} split, walks and turns (SRA per style by the full judge):\n{table.to_string()}")
    pd.concat(rows).to_csv(args.out / "sweep.csv")
    print(f"\nwrote {args.out / 'sweep.csv'} (chosen step: {record.extra.get('selection', {}).get('chosen_step')})")


if __name__ == "__main__":
    main()
