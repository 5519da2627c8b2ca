# Defaults of the `evaluate` config section (reslgan.evaluate.run.evaluate); a workflow config's `evaluate:` section
# overrides any of them, and an unknown key is an error. The schema (workflow/schemas/config.schema.yaml) is
# generated from this file (reslgan/common/config.py).
methods: [reslgan, no_recon, with_refine, identity, offset, gram]  # trained variants are named by their variant (full: reslgan)
split: !choice [test, val, train]  # the neutral clips of this split are the inputs (val: to tune settings without the test split)
neutral_style: !spec {default: null, type: ["null", string]}  # the input style (default: the full model's neutral style)
styles: !spec {default: null, type: ["null", array], items: {type: string}}  # target styles (default: every style the full model knows, neutral excluded)
max_clips: !spec {default: null, type: ["null", integer], minimum: 1}  # cap on the input clips (null: all)
fix_feet: true           # pin the feet during the input's contacts, as `reslgan stylize` does by default
posture: !choice [drop, keep]  # the input performer's own posture, as `reslgan stylize --posture` (the offset baseline too)
traj_window_s: 4.0       # window of the root-trajectory errors (s)
skating_height_m: 0.05   # contact: toe below its rest height + this in two consecutive frames
skating_speed_mps: 0.5   # skating: in contact and faster than this horizontally
spectrum_max_hz: 10.0    # frequency grid of the spectral distance, 0..max_hz
spectrum_bins: 81
key_joints: {}           # style -> joint names (and optional "default"); else metrics.KEY_JOINTS
max_exemplars: 64        # real train windows per style used as exemplars (spectra, Gram targets)
gram_iterations: 200     # Adam iterations of the Gram baseline per clip and style
gram_lr: 0.03
gram_content_weight: 1.0
gram_style_weight: 1.0
strengths: !spec {default: [0.0, 0.5, 1.0, 1.5], items: {type: number, minimum: 0, maximum: 2}}  # the strength curve: the full model at each --strength (strength.csv)
pace_table: true         # also stylise the walks and turns with --pace style (pace.csv)
controls_table: true     # also measure the style controls on the walks and turns (controls.csv: posture / dynamics split, parts, strength, mix)
gram_max_clips: 5        # the Gram baseline (the slow one) runs on the first N input clips only (walks first)
judge_seeds: !spec {default: [0, 1, 2], items: {type: integer}, minItems: 1}  # each judge is an ensemble of one classifier per seed (mean probabilities), the same whatever the models' seed
classifier_epochs: 15    # the judges (style, pose-only style, action): at most this many epochs ...
classifier_steps_per_epoch: 100  # ... of this many class-balanced batches
classifier_batch_size: 64
classifier_lr: 1.0e-3
classifier_patience: 3   # early stop after this many epochs without a better val accuracy
classifier_width: 64
min_style_accuracy: 0.8  # below this (on real test windows) the summary and report warn that SRA means little
fmd_max_windows: 1024    # cap on real reference windows per style for FMD
sample_clips: 1          # input clips per method x style written as BVH under samples/ (walks and turns first)
sample_gif_methods: [reslgan, no_recon, with_refine, offset, gram]  # which of those get a side-by-side GIF
sample_gif_styles: 3     # GIFs for the first N target styles only (a GIF takes ~1 s and ~0.5-1 MB)
gif_seconds: 6.0
gif_fps: 10.0
gif_dpi: 60
report_max_gifs: 8       # GIFs embedded in report.html (all of them are in samples/)
figure_clip: !spec {default: null, type: ["null", integer], minimum: 0}  # which input clip (index) Figs. 5 and 8 show; null: the first walk or turn
device: auto             # auto: RESLGAN_DEVICE, else CUDA when present, else CPU (gram always runs on the CPU)
training_logs: {}        # name -> CSV; default: <model stem>.log.csv beside each model file
