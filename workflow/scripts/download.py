"""Snakemake script of rule download: unpack, then call reslgan.data.sources.cmu_catalog."""
from reslgan.common.logs import log_to
from reslgan.data.sources import cmu_catalog

with log_to(snakemake.log[0]):  # noqa: F821
    cmu_catalog(
        snakemake.params.cfg, snakemake.params.raw_dir, snakemake.output.catalog,  # noqa: F821
        snakemake.output.rejects, snakemake.output.lock, snakemake.params.on_bad_input,  # noqa: F821
        styles=snakemake.params.styles,  # noqa: F821
    )
