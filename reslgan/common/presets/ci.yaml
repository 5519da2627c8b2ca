# Preset `ci`, a workflow overlay: tiny synthetic data, tiny models, seconds per stage (CI and the test suite; not
# for quality). `snakemake --configfile config/ci.yaml` (config/ci.yaml is a link to this file); its `train` section
# is also the training preset `ci` (`train: {preset: ci}`, resolve_config({"preset": "ci"})), over default.yaml.
source: synthetic
styles: null            # every synthetic style (config.yaml keeps the real data's)
synthetic:
  clips_per_style: 4
  styles: [neutral, tired, zombie]
  actions: [walk, run]
  seconds: 3.0
windows:
  length: 60
  stride: 30
split:
  val: 0.2
  test: 0.25
train:
  refine: {channels: [16, 16], batch_size: 8, epochs: 2, max_steps: 10, val_every: 5, checkpoint_every: 5}
  generator: {enc_hidden: 16, hidden: 16}
  discriminator: {channels: 16}
  gan: {batch_size: 8, lr_g: 1.0e-3, lr_d: 1.0e-3, decay_start_epoch: 1, epochs: 2, max_steps: 10, checkpoint_every: 5,
        select_every: 5, min_windows_per_style: 1}
evaluate:
  classifier_steps_per_epoch: 30
  gram_iterations: 20
  gram_max_clips: 2
  sample_gif_styles: 1
  gif_seconds: 2.0
