"""Snakemake script of rule synthesize: unpack, then call reslgan.data.sources.synthetic_catalog."""
from reslgan.common.logs import log_to
from reslgan.data.sources import synthetic_catalog

with log_to(snakemake.log[0]):  # noqa: F821
    synthetic_catalog(
        snakemake.params.cfg, snakemake.params.raw_dir, snakemake.output.catalog,  # noqa: F821
        snakemake.output.rejects, snakemake.params.seed, styles=snakemake.params.styles,  # noqa: F821
    )
