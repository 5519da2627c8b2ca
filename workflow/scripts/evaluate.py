"""Snakemake script of rule evaluate: unpack, then call reslgan.evaluate.run.evaluate."""
from pathlib import Path

from reslgan.common.logs import log_to
from reslgan.evaluate.run import evaluate

shards = Path(snakemake.input.shards)  # noqa: F821
with log_to(snakemake.log[0]):  # noqa: F821
    evaluate(
        shards / "index.parquet", shards / "stats.npz", list(snakemake.input.stores),  # noqa: F821
        dict(zip(snakemake.params.variants, snakemake.input.models, strict=True)),  # noqa: F821
        snakemake.input.refine, snakemake.output[0], snakemake.params.cfg,  # noqa: F821
        seed=snakemake.params.seed, full_config=snakemake.params.config, threads=snakemake.threads,  # noqa: F821
        judges_dir=snakemake.input.judges,  # noqa: F821
    )
