# Used automatically by `snakemake` run in this folder (Snakemake looks for workflow/profiles/default).
cores: 2
printshellcmds: true
show-failed-logs: true
rerun-incomplete: true
