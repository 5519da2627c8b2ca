"""Snakemake script of rule release_model: unpack, then call reslgan.release.make_release."""
from pathlib import Path

from reslgan.common.logs import log_to
from reslgan.release import make_release

with log_to(snakemake.log[0]):  # noqa: F821
    make_release(snakemake.input.model, Path(snakemake.input.shards) / "index.parquet", snakemake.output[0],  # noqa: F821
                 licence=snakemake.params.licence, config=snakemake.params.cfg)  # noqa: F821
