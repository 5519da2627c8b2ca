"""Snakemake script of rule add_style_fewshot: unpack, then call reslgan.evaluate.fewshot.add_from_split."""
from pathlib import Path

from reslgan.common.logs import log_to
from reslgan.evaluate.fewshot import add_from_split

shards = Path(snakemake.input.shards)  # noqa: F821
with log_to(snakemake.log[0]):  # noqa: F821
    add_from_split(
        shards / "index.parquet", Path(snakemake.input.model), snakemake.wildcards.style,  # noqa: F821
        int(snakemake.wildcards.clips), Path(snakemake.output.model), Path(snakemake.output.record),  # noqa: F821
        steps=snakemake.params.steps, seed=snakemake.params.seed, threads=snakemake.threads,  # noqa: F821
        lr=snakemake.params.lr,  # noqa: F821
    )
