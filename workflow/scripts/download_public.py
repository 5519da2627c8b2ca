"""Snakemake script of rule download_public: unpack, then call reslgan.data.sources.public_catalog."""
from reslgan.common.logs import log_to
from reslgan.data.sources import public_catalog

with log_to(snakemake.log[0]):  # noqa: F821
    public_catalog(
        snakemake.params.cfg, snakemake.params.raw_dir, snakemake.output.catalog,  # noqa: F821
        snakemake.output.rejects, styles=snakemake.params.styles,  # noqa: F821
    )
