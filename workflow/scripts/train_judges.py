"""Snakemake script of rule judges: unpack, then call reslgan.evaluate.judges.train_judge_files."""
from pathlib import Path

from reslgan.common.logs import log_to
from reslgan.evaluate.judges import train_judge_files

shards = Path(snakemake.input.shards)  # noqa: F821
with log_to(snakemake.log[0]):  # noqa: F821
    train_judge_files(shards / "index.parquet", shards / "stats.npz", snakemake.output[0],  # noqa: F821
                      snakemake.params.cfg, snakemake.params.fps, threads=snakemake.threads)  # noqa: F821
