"""Snakemake script of rule fewshot_summary: unpack, then call reslgan.evaluate.fewshot.write_summary."""
from pathlib import Path

from reslgan.common.logs import log_to
from reslgan.evaluate.fewshot import write_summary

with log_to(snakemake.log[0]):  # noqa: F821
    write_summary(
        dict(zip(snakemake.params.styles, map(Path, snakemake.input.evals), strict=True)),  # noqa: F821
        [Path(p) for p in snakemake.input.records], Path(snakemake.output.summary),  # noqa: F821
        Path(snakemake.output.table),  # noqa: F821
    )
