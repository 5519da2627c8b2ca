"""Snakemake script of rule seeds_summary: unpack, then call reslgan.evaluate.seeds.write_seed_summary."""
from reslgan.common.logs import log_to
from reslgan.evaluate.seeds import write_seed_summary

with log_to(snakemake.log[0]):  # noqa: F821
    write_seed_summary(
        list(snakemake.input.evals), snakemake.params.seeds,  # noqa: F821
        snakemake.output.summary, snakemake.output.table,  # noqa: F821
    )
