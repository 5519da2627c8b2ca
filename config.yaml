# reslgan default configuration: download a CMU selection, train the default CPU preset, evaluate.
# Overlays (merged over this file): --configfile config/ci.yaml (tiny, synthetic), config/shared.yaml
# (the real files in ../shared/mocap), config/paper.yaml (the paper's training settings, for a GPU).
seed: 0
data_dir: data
results_dir: results
fps: 60                 # canonical frame rate after resampling (slerp)
on_bad_input: skip      # skip: bad files go to data/rejects.tsv and the run goes on; fail: stop at the first
data_jobs: 2            # the catalogue is split into this many prepare jobs (each batches many files)
gpu: 1                  # GPU rules ask for resources gpu=1 (give --resources gpu=N to share N cards)
styles: null            # keep only these styles (null: all); others are listed in the rejects table
variants: [full, no_recon, with_refine]   # GAN variants to train and compare (reslgan/presets/variants.yaml has more)
seeds: [0, 1, 2]        # training seeds of the headline table (target results/seeds/summary.md; not part of results/eval)

source: cmu             # cmu | bvh_dir | synthetic

download:
  # URL template ({subject}, {trial}) or a local mirror folder laid out as {subject:03d}/{trial}.bvh
  source: "https://raw.githubusercontent.com/una-dinosauria/cmu-mocap/master/data/{subject:03d}/{trial}.bvh"
  index_csv: ""         # optional CMU_data.csv (capture rates); built-in table of 60-fps subjects otherwise
  timeout_s: 30
  retries: 4
  trials:
    # neutral walks and runs from several subjects
    - {trial: "02_01", action: walk, style: neutral}
    - {trial: "05_01", action: walk, style: neutral}
    - {trial: "06_01", action: walk, style: neutral}
    - {trial: "07_01", action: walk, style: neutral}
    - {trial: "08_01", action: walk, style: neutral}
    - {trial: "12_01", action: walk, style: neutral}
    - {trial: "12_02", action: walk, style: neutral}
    - {trial: "16_15", action: walk, style: neutral}
    - {trial: "35_01", action: walk, style: neutral}
    - {trial: "35_02", action: walk, style: neutral}
    - {trial: "137_29", action: walk, style: neutral}
    - {trial: "09_01", action: run, style: neutral}
    - {trial: "09_02", action: run, style: neutral}
    - {trial: "16_35", action: run, style: neutral}
    - {trial: "16_36", action: run, style: neutral}
    # stylized walks
    - {trial: "104_41", action: walk, style: zombie}
    - {trial: "104_42", action: walk, style: zombie}
    - {trial: "104_43", action: walk, style: zombie}
    - {trial: "120_22", action: walk, style: zombie}
    - {trial: "91_09", action: walk, style: drunk}
    - {trial: "137_16", action: walk, style: drunk}
    - {trial: "91_14", action: walk, style: depressed}
    - {trial: "142_05", action: walk, style: depressed}
    - {trial: "137_33", action: walk, style: old}
    - {trial: "142_07", action: walk, style: old}
    - {trial: "137_38", action: walk, style: sexy}
    - {trial: "142_18", action: walk, style: sexy}
    - {trial: "137_04", action: walk, style: cat}
    - {trial: "137_08", action: walk, style: chicken}
    - {trial: "137_12", action: walk, style: dinosaur}
    - {trial: "137_20", action: walk, style: gangly_teen}
    - {trial: "137_24", action: walk, style: graceful_lady}
    - {trial: "137_42", action: walk, style: strong_man}
    - {trial: "142_01", action: walk, style: childish}
    - {trial: "142_08", action: walk, style: happy}
    - {trial: "142_15", action: walk, style: sad}
    - {trial: "142_22", action: walk, style: sneaky}

bvh_dir:
  root: ""              # folder the labels table's paths are relative to (default: the table's folder)
  labels: ""            # TSV/CSV with path (or relpath), action, style[, subject, skeleton, fps]
  style_map: {}         # rename styles, e.g. {exhausted: tired}
  skeleton_aliases: {}  # map the table's skeleton names to reslgan families

synthetic:
  clips_per_style: 6
  styles: [neutral, tired, zombie]
  actions: [walk, run]
  seconds: 8.0

windows:
  length: 240           # frames per window (4 s at 60 fps); the model does not depend on it
  stride: 120
  per_shard: 4096       # windows per HDF5 shard file

split:
  val: 0.1
  test: 0.15


# training (reslgan.train; every key is documented in docs/training_config.md). The preset gives all values;
# any key set here overrides one of them (e.g. gan: {max_steps: 3000}). default: CPU, <= 30 min on 2 cores.
train:
  preset: default
resources:
  refine_mem_mb: 2000
  gan_mem_mb: 2000       # fits a 4 GB GTX card with the default preset

evaluate: {}            # keys and defaults: reslgan/presets/evaluate.yaml

# Batch stylization by the workflow (target results/stylized): every BVH of `inputs` (files or folders) into every
# style (null: all the model knows), with the `variant` model; OUT/<style>/<name>.bvh plus index.tsv and rejects.tsv.
stylize:
  inputs: []
  styles: null
  variant: full
  skeleton: auto
  fix_feet: true
