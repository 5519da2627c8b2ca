# Your settings for the reslgan workflow: set here only what you change. Every key, its default and its type is
# in reslgan/presets/workflow.yaml (data, split, resources, batch `stylize`), reslgan/presets/default.yaml (`train`)
# and reslgan/presets/evaluate.yaml (`evaluate`); an unknown key or a wrong type stops the run before any job.
# Overlays (merged over this file): --configfile config/ci.yaml (tiny, synthetic), config/shared.yaml (the real
# files in ../shared/mocap), config/paper.yaml (the paper's training settings, for a GPU).
# With the defaults: download a CMU selection, train the default CPU preset, evaluate.
train:
  preset: default       # default (CPU, <= 30 min on 2 cores) | paper | ci
