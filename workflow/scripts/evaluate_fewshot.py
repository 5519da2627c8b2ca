"""Snakemake script of rule evaluate_fewshot: unpack, then call reslgan.evaluate.run.evaluate."""
from pathlib import Path

from reslgan.common.logs import log_to
from reslgan.evaluate.run import evaluate

shards = Path(snakemake.input.shards)  # noqa: F821
with log_to(snakemake.log[0]):  # noqa: F821
    evaluate(
        shards / "index.parquet", shards / "stats.npz", list(snakemake.input.stores),  # noqa: F821
        {"full": snakemake.input.trained_in}, snakemake.input.refine, snakemake.output[0],  # noqa: F821
        snakemake.params.cfg, seed=snakemake.params.seed, threads=snakemake.threads,  # noqa: F821
        judges_dir=snakemake.input.judges,  # noqa: F821
        named=dict(zip(snakemake.params.names, snakemake.input.added, strict=True)),  # noqa: F821
    )
