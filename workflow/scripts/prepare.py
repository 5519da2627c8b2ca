"""Snakemake script of rule prepare: unpack, then call reslgan.data.dataset.prepare_batch."""
from reslgan.common.logs import log_to
from reslgan.data.dataset import prepare_batch

with log_to(snakemake.log[0]):  # noqa: F821
    prepare_batch(
        snakemake.input.catalog, int(snakemake.wildcards.batch), snakemake.params.n_batches,  # noqa: F821
        snakemake.output.store, snakemake.output.rejects,  # noqa: F821
        fps=float(snakemake.params.fps), on_bad_input=snakemake.params.on_bad_input,  # noqa: F821
    )
