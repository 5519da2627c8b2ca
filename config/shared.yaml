# Overlay: run the pipeline on the real files in ../shared/mocap (CMU, Xia, m21 and Bandai folders),
# labels from its MANIFEST.tsv. `snakemake -j2 results/eval --configfile config/shared.yaml`.
# 97 % of these files are Bandai Namco Research data under CC BY-NC 4.0 (non-commercial use only).
source: bvh_dir
data_dir: data/shared
results_dir: results
bvh_dir:
  root: ../shared/mocap
  labels: ../shared/mocap/MANIFEST.tsv
  skeleton_aliases:
    "cmu_mb2010_31j(xia_retarget)": cmu_mb2010_31j
    m21_cmu21j: cmu_m21
# styles with enough real clips for a train/val/test split (zombie has one clip here: see README)
styles: [neutral, tired, old, active, feminine, masculine, youthful]
windows:
  length: 120           # most real runs here last 2-4 s: 2-s windows keep them
  stride: 60
release:
  licence: "CC BY-NC 4.0, non-commercial use only: almost all of the training clips are Bandai-Namco-Research-Motiondataset 1 and 2 (c) 2022 Bandai Namco Research Inc.; the others CMU (free for any use), Xia et al. and BFA (their repositories' terms)"
