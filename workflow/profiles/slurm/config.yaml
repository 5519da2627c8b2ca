# Beyond one machine: `snakemake --workflow-profile workflow/profiles/slurm results/eval`
# (needs `pip install snakemake-executor-plugin-slurm`; rules' resources gpu/mem_mb/threads map to SLURM).
executor: slurm
jobs: 20
default-resources:
  slurm_partition: "main"
  runtime: 120
  mem_mb: 4000
set-resources:
  pretrain_refine:
    slurm_extra: "'--gres=gpu:1'"
  train_gan:
    slurm_extra: "'--gres=gpu:1'"
