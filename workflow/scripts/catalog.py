"""Snakemake script of rule catalog: unpack, then call reslgan.data.sources.dir_catalog."""
from reslgan.common.logs import log_to
from reslgan.data.sources import dir_catalog

with log_to(snakemake.log[0]):  # noqa: F821
    dir_catalog(
        snakemake.params.cfg, snakemake.output.catalog, snakemake.output.rejects,  # noqa: F821
        snakemake.params.styles,  # noqa: F821
    )
