"""Snakemake script of rule pretrain_refine: unpack, then call reslgan.train.refine.pretrain_refine."""
from pathlib import Path

from reslgan.common.logs import log_to
from reslgan.train.refine import pretrain_refine

shards = Path(snakemake.input.shards)  # noqa: F821
with log_to(snakemake.log[0]):  # noqa: F821
    pretrain_refine(
        shards / "index.parquet", shards / "stats.npz", snakemake.output.model,  # noqa: F821
        snakemake.output.log_csv, snakemake.output.curve, snakemake.params.cfg,  # noqa: F821
        seed=snakemake.params.seed, device="auto" if snakemake.resources.gpu else "cpu", threads=snakemake.threads,  # noqa: F821
    )
