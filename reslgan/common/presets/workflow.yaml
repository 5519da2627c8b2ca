# Defaults of the workflow config, one line per key (type tags: reslgan/common/config.py). Set your values in config.yaml
# (or an overlay given with --configfile); they are merged over these, and an unknown key is an error.
seed: !spec {default: 0, minimum: 0}
data_dir: data
results_dir: results
# canonical frame rate after resampling (slerp)
fps: !spec {default: 60, type: number, exclusiveMinimum: 0, maximum: 240}
# skip: bad files go to data/rejects.tsv and the run goes on; fail: stop at the first
on_bad_input: !choice [skip, fail]
data_jobs: !spec {default: 2, minimum: 1, maximum: 64}   # the catalogue is split into this many prepare jobs
gpu: !spec {default: 1, minimum: 0}   # GPU rules ask for resources gpu=1 (give --resources gpu=N to share N cards)
# keep only these styles (null: all); others are listed in the rejects table
styles: !spec {default: null, type: ["null", array], items: {type: string}, minItems: 2}
# GAN variants to train and compare (reslgan/common/presets/variants.yaml has more)
variants: !spec {default: [full, no_recon, with_refine], minItems: 1}
# training seeds of the headline table (target results/seeds/summary.md; not part of results/eval)
seeds: !spec {default: [0, 1, 2], minItems: 1, items: {type: integer, minimum: 0}}

source: !choice [cmu, public, bvh_dir, synthetic]  # cmu | public (pinned files of public repositories) | bvh_dir | synthetic

download:
  # source: public: base URL (or local folder) of the files pinned in `files`, at <base>/<owner>/<repo>/<commit>/<path>
  github_raw: "https://raw.githubusercontent.com"
  files: ""             # source: public: the pinned table (empty: reslgan/common/presets/public_mocap.tsv, config/shared.yaml's files)
  # URL template ({subject}, {trial}) or a local mirror folder laid out as {subject:03d}/{trial}.bvh
  source: "https://raw.githubusercontent.com/una-dinosauria/cmu-mocap/master/data/{subject:03d}/{trial}.bvh"
  index_csv: ""         # optional CMU_data.csv (capture rates); built-in table of 60-fps subjects otherwise
  timeout_s: !spec {default: 30, type: number, exclusiveMinimum: 0}
  retries: !spec {default: 4, minimum: 0}
  trials: !spec
    type: array
    minItems: 1
    items:
      type: object
      additionalProperties: false
      required: [trial, action, style]
      properties:
        trial: {type: string, pattern: "^[0-9]{1,3}_[0-9]{1,2}$"}
        action: {type: string}
        style: {type: string}
        skeleton: {type: string}
    default:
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
  style_map: !spec {default: {}, additionalProperties: {type: string}}  # rename styles, e.g. {exhausted: tired}
  # map the table's skeleton names to reslgan families
  skeleton_aliases: !spec {default: {}, additionalProperties: {type: string}}

synthetic:
  clips_per_style: !spec {default: 6, minimum: 1}
  styles: !spec {default: [neutral, tired, zombie], minItems: 2}
  actions: !spec {default: [walk, run], minItems: 1, items: {enum: [walk, run]}}
  seconds: !spec {default: 8.0, exclusiveMinimum: 0}

windows:
  length: !spec {default: 240, minimum: 8}  # frames per window (4 s at 60 fps); the model does not depend on it
  stride: !spec {default: 120, minimum: 1}
  per_shard: !spec {default: 4096, minimum: 1}  # windows per HDF5 shard file

split:
  val: !spec {default: 0.1, minimum: 0, maximum: 0.5}
  test: !spec {default: 0.15, minimum: 0, maximum: 0.5}


# training (reslgan.train): `preset` (default, paper, ci) gives all values, reslgan/common/presets/default.yaml lists them
# (docs/training_config.md explains them); any key set here overrides one (e.g. gan: {max_steps: 3000}).
train: {}
resources:
  refine_mem_mb: !spec {default: 2000, minimum: 100}
  gan_mem_mb: !spec {default: 2000, minimum: 100}  # fits a 4 GB GTX card with the default preset

evaluate: {}            # keys and defaults: reslgan/common/presets/evaluate.yaml

# The few-shot measurement of `reslgan add-style` (target results/fewshot/summary.md): per style, a model trained
# without it (R included), then the style added back from `clips` train-split clips of it, evaluated on the test split
# beside the default model (results/models/gan_full.npz), which was trained with it from the start.
fewshot:
  styles: !spec {default: [youthful, feminine], items: {type: string}, minItems: 1}
  clips: !spec {default: [1, 3, 10], items: {type: integer, minimum: 1}, minItems: 1}
  steps: !spec {default: null, type: ["null", integer], minimum: 1}  # add-style steps (null: its default)
  lr: !spec {default: null, type: ["null", number], exclusiveMinimum: 0}  # add-style --lr (null: its default)
  seed: !spec {default: 0, minimum: 0}
  draws: !spec {default: 3, minimum: 1}  # draws of clips per count (clip order and add-style seed: seed + draw); the table gives each and their mean
  evaluate: !spec {default: {strengths: [1.0], pace_table: false, sample_gif_styles: 0}, type: object}  # over the `evaluate` section

# Batch stylization by the workflow (target results/stylized): every BVH of `inputs` (files or folders) into every
# style (null: all the model knows), with the `variant` model; OUT/<style>/<name>.bvh plus index.tsv and rejects.tsv.
# the release model (target results/release/model.npz; `make bundle-model` copies it into the package): the licence
# of its training data, which the model inherits, written into its record
release:
  licence: "CMU Graphics Lab Motion Capture Database: free for research and commercial use (mocap.cs.cmu.edu)"

stylize:
  inputs: !spec {default: [], items: {type: string}}
  styles: !spec {default: null, type: ["null", array], items: {type: string}, minItems: 1}
  variant: full
  model: !spec {default: null, type: ["null", string]}  # a model file to use instead (e.g. one `reslgan add-style` wrote); null: results/models/gan_<variant>.npz
  skeleton: auto
  fix_feet: true
  rig: !choice [own, canonical]  # write each output on its input's own rig (default) or the canonical 21 joints
