"""Snakemake script of rule stylize_library: unpack, then call reslgan.inference.batch.stylize_library.

The ``__main__`` guard matters here: the worker processes (spawned) import this file again, and must not
start the job a second time.
"""
from reslgan.common.logs import log_to
from reslgan.inference.batch import stylize_library
from reslgan.inference.options import StylizeOptions

if __name__ == "__main__":
    cfg = snakemake.params.cfg  # noqa: F821
    with log_to(snakemake.log[0]):  # noqa: F821
        options = StylizeOptions(skeleton=cfg["skeleton"], fix_feet=cfg["fix_feet"], rig=cfg["rig"])
        stylize_library(
            snakemake.input.model, list(snakemake.input.inputs), snakemake.output[0], options,  # noqa: F821
            styles=cfg["styles"], on_bad_input=snakemake.params.on_bad_input, jobs=snakemake.threads,  # noqa: F821
        )
