"""Snakemake script of rule train_gan: unpack, then call reslgan.evaluate.snapshots.train_selected."""
from pathlib import Path

from reslgan.common.logs import log_to
from reslgan.evaluate.snapshots import train_selected

shards = Path(snakemake.input.shards)  # noqa: F821
with log_to(snakemake.log[0]):  # noqa: F821
    train_selected(
        shards / "index.parquet", shards / "stats.npz", snakemake.input.refine,  # noqa: F821
        snakemake.output.model, snakemake.output.log_csv, snakemake.output.curve,  # noqa: F821
        snakemake.params.cfg, variant=snakemake.wildcards.variant, seed=snakemake.params.seed,  # noqa: F821
        stores=list(snakemake.input.get("stores", [])), judges_dir=snakemake.input.get("judges"),  # noqa: F821
        device="auto" if snakemake.resources.gpu else "cpu", threads=snakemake.threads,  # noqa: F821
    )
