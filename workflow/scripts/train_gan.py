"""Snakemake script of rule train_gan: unpack, then call reslgan.train.gan.train_gan."""
from pathlib import Path

from reslgan.logs import log_to
from reslgan.train.gan import train_gan

shards = Path(snakemake.input.shards)  # noqa: F821
with log_to(snakemake.log[0]):  # noqa: F821
    train_gan(
        shards / "index.parquet", shards / "stats.npz", snakemake.input.refine,  # noqa: F821
        snakemake.output.model, snakemake.output.log_csv, snakemake.output.curve,  # noqa: F821
        snakemake.params.cfg, variant=snakemake.wildcards.variant, seed=snakemake.params.seed,  # noqa: F821
        device="auto" if snakemake.resources.gpu else "cpu", threads=snakemake.threads,  # noqa: F821
    )
