# Your settings for the reslgan workflow: set here only what you change. Every key, its default and its type is
# in reslgan/common/presets/workflow.yaml (data, split, resources, batch `stylize`), reslgan/common/presets/default.yaml (`train`)
# and reslgan/common/presets/evaluate.yaml (`evaluate`); an unknown key or a wrong type stops the run before any job.
# Overlays (merged over this file): --configfile config/ci.yaml (tiny, synthetic), config/shared.yaml (the same
# files read from ../shared/mocap), config/cmu.yaml (a CMU selection only, free for any use), config/paper.yaml
# (the paper's training settings, for a GPU).
# As set here: the files the README's headline is measured on, fetched from the public repositories they came from
# (pinned in reslgan/common/presets/public_mocap.tsv; `download.github_raw` points at a mirror), the default CPU preset.
# Almost all of them are Bandai Namco Research data under CC BY-NC 4.0 (non-commercial use only), and so is a model
# trained on them.
source: public
styles: [neutral, tired, old, active, feminine, masculine, youthful]   # styles with enough real clips for a split
windows:
  length: 120           # most real runs here last 2-4 s: 2-s windows keep them
  stride: 60
release:
  licence: "CC BY-NC 4.0, non-commercial use only: almost all of the training clips are Bandai-Namco-Research-Motiondataset 1 and 2 (c) 2022 Bandai Namco Research Inc.; the others CMU (free for any use), Xia et al. and BFA (their repositories' terms)"
train:
  preset: default       # default (CPU, <= 30 min on 2 cores) | paper | ci
