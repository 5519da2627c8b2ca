# Overlay: the files config/shared.yaml reads, fetched from the public repositories they came from (pinned by
# repository, commit, path and sha256 in reslgan/presets/public_mocap.tsv; `download.github_raw` points at a mirror).
# `snakemake -j2 results/eval --configfile config/public.yaml` trains and evaluates what the README reports.
# Almost all of these files are Bandai Namco Research data under CC BY-NC 4.0 (non-commercial use only).
source: public
data_dir: data/public
styles: [neutral, tired, old, active, feminine, masculine, youthful]
windows:
  length: 120
  stride: 60
release:
  licence: "CC BY-NC 4.0, non-commercial use only: almost all of the training clips are Bandai-Namco-Research-Motiondataset 1 and 2 (c) 2022 Bandai Namco Research Inc.; the others CMU (free for any use), Xia et al. and BFA (their repositories' terms)"
