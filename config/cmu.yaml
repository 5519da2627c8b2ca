# Overlay: train on the CMU selection of `download.trials` (reslgan/common/presets/workflow.yaml) only, downloaded from the
# public CMU BVH mirror: CMU's data is free for research and commercial use, and so is a model trained on it.
# `snakemake -j2 results/eval --configfile config/cmu.yaml`; `make release-model RELEASE_CONFIG=config/cmu.yaml`.
source: cmu
data_dir: data/cmu
styles: null
windows:
  length: 240
  stride: 120
release:
  licence: "CMU Graphics Lab Motion Capture Database: free for research and commercial use (mocap.cs.cmu.edu)"
