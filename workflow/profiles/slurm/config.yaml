# SLURM through Snakemake's own executor: `.venv/bin/pip install -e '.[slurm]'` (the plugin, pinned), then
#   snakemake --workflow-profile workflow/profiles/slurm results/eval
# Every job is one sbatch. The plugin maps the rules' resources itself (nothing here in slurm_extra):
#   threads -> --cpus-per-task (--cpus-per-gpu for a GPU job), mem_mb -> --mem, runtime (minutes) -> -t,
#   gpu (training rules, from the config key `gpu`) -> --gpus=N. On a CPU-only cluster: --config gpu=0
#   (a node without GPUs never starts a job that asks for one). It refuses --gres/--gpus/--mem/-c/-t... in
#   slurm_extra; for a GPU model use the resource gpu_model (e.g. --set-resources train_gan:gpu_model=a100).
# Your site's settings, not set here: uncomment and fill slurm_partition / slurm_account below (or pass
# --slurm-no-account where there are no accounts). Without accounting (no slurmdbd, sacct has no data):
# --slurm-status-command squeue (needs MinJobAge >= 3 x the first status wait).
# A job that fails or is killed by the scheduler (scancel, preemption, time limit) is submitted once more
# (retries: 1); training resumes from its newest checkpoint in results/models/<model>.ckpt/.
executor: slurm
jobs: 20
retries: 1
latency-wait: 60
rerun-incomplete: true
printshellcmds: true
show-failed-logs: true
default-resources:
  runtime: 120
  mem_mb: 4000
  # slurm_partition: "gpu"
  # slurm_account: "my_project"
