"""Snakemake script of rule shards: unpack, then call reslgan.data.dataset.build_shards."""
from reslgan.common.logs import log_to
from reslgan.data.dataset import build_shards

with log_to(snakemake.log[0]):  # noqa: F821
    build_shards(
        list(snakemake.input.stores), list(snakemake.input.rejects), snakemake.output.shards,  # noqa: F821
        snakemake.output.rejects, windows=snakemake.params.windows, split=snakemake.params.split,  # noqa: F821
        seed=snakemake.params.seed,  # noqa: F821
    )
