# The default training preset: a CPU budget (refine + three GANs on the real data of config/shared.yaml in about
# 20 minutes on 2 cores). Every key is documented in docs/training_config.md; presets `paper` and `ci` override
# some of these values, a workflow config's `train:` section overrides any of them.
fps: 60.0
refine:
  channels: [128, 128]
  kernel: 5
  pool: 2
  dropout: 0.1
  upsample: !choice [linear, nearest]
  batch_size: 32
  lr: 1.0e-3
  epochs: !spec {default: 40, type: [integer, "null"], minimum: 1}
  max_steps: !spec {default: 1200, type: [integer, "null"], minimum: 1}
  val_every: 100
  checkpoint_every: 200
  keep_checkpoints: 2
  exclude_styles: !spec {default: [], items: {type: string}}  # styles R never sees (the few-shot measurement: fewshot in the workflow config)
generator:
  enc_hidden: 128
  hidden: 96
  transfer_layers: 2
  output_init_scale: 0.1
  keep_root: true
  posture_prior: !choice [speed, none, plain]  # G starts from each style's mean pose offset from neutral at the same speed (none: off)
discriminator:
  channels: 64
  kernel: 5
  layers: 2
  inputs: !choice [pose, all]
gan:
  batch_size: 32
  lr_g: 2.0e-4
  lr_d: 1.0e-4
  rmsprop_alpha: 0.99
  decay_start_epoch: 20
  lr_gamma: 0.97
  epochs: !spec {default: 1000, type: [integer, "null"], minimum: 1}
  max_steps: !spec {default: 1200, type: [integer, "null"], minimum: 1}
  d_steps: 1
  adversarial: !choice [wgan-gp, bce, hinge]
  gp_weight: 10.0
  drift_weight: 1.0e-3
  pairing: !choice [speed, random]
  pairing_k: 16
  input_posture_jitter: !spec {default: 0.0, minimum: 0}  # G's training inputs shifted by a random neutral clip's posture offset x this (0: off; docs/results.md)
  posture_from: !choice [walks, all]  # windows the posture prior is measured on: walks and turns only, or all (docs/training_config.md)
  ema_decay: !spec {default: 0.995, minimum: 0, exclusiveMaximum: 1}  # the saved G is this average of its weights over steps (0: the last step's weights)
  select_every: !spec {default: 200, minimum: 0}  # keep G's average every this many steps; the model file gets the one the judges rate best (0: the last step)
  select_from: !spec {default: 0.4, minimum: 0, maximum: 1}  # candidates from this share of the run on (the last step is always one)
  select_splits: !spec {default: [val, train], minItems: 1, items: {enum: [val, train]}}  # whose neutral walks the judges rate the snapshots on (never test)
  select_tolerance: !spec {default: 0.05, minimum: 0, maximum: 1}  # publish the latest snapshot whose worst style is within this of the best one's
  adversarial_on: !choice [output, raw]
  weights:
    adversarial: 1.0
    refine: 0.0           # R is not part of the default model (variant with_refine: the paper's R, in delta mode)
    root_velocity: 5.0
    trajectory: 0.5
    bone_length: 300000.0  # with the posture term: G's joints stay on the bones the IK puts back (docs/training_config.md)
    joint_velocity: 0.25
    change_acceleration: 1.0
    foot_contact: 10.0
    foot_height: 100.0
    posture: 3000000.0    # each window's mean pose change pulled to its style's posture prior (m^2)
  neutral_style: neutral
  min_windows_per_style: 8
  exclude_styles: !spec {default: [], items: {type: string}}  # styles left out of G's and D's training (the few-shot measurement)
  adaptation_windows: !spec {default: 128, minimum: 1}  # neutral train windows the model file keeps for `reslgan add-style`
  checkpoint_every: 250
  keep_checkpoints: 2
inference:  # baked into the model file: how `reslgan stylize` and the evaluation run it
  refine_window: !spec {default: null, type: [integer, "null"], minimum: 1}
  refine_hop: !spec {default: null, type: [integer, "null"], minimum: 1}
  refine_mode: !choice [none, delta, full]  # none: output = input + low-passed change of G (R is pretrained for with_refine and gram only)
  smooth_sigma_frames: 3.0
