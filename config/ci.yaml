# Overlay for CI and the test suite: tiny synthetic data, tiny models, seconds per stage.
source: synthetic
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
  preset: ci
evaluate:
  classifier_steps_per_epoch: 30
  gram_iterations: 20
  gram_max_clips: 2
  sample_gif_styles: 1
  gif_seconds: 2.0
