$schema: "https://json-schema.org/draft/2020-12/schema"
description: reslgan workflow configuration (config.yaml plus overlays in config/)
type: object
required: [seed, data_dir, results_dir, fps, on_bad_input, data_jobs, gpu, variants, source, windows, split,
           train, resources, evaluate, seeds, stylize]
properties:
  seed: {type: integer, minimum: 0}
  data_dir: {type: string}
  results_dir: {type: string}
  fps: {type: number, exclusiveMinimum: 0, maximum: 240}
  on_bad_input: {enum: [skip, fail]}
  data_jobs: {type: integer, minimum: 1, maximum: 64}
  gpu: {type: integer, minimum: 0}
  styles:
    oneOf: [{type: "null"}, {type: array, items: {type: string}, minItems: 2}]
  variants:
    type: array
    minItems: 1
    items: {enum: [full, no_recon, with_refine, baseline, no_keep_root, no_pose_d, no_pairing, no_feet, no_smooth, no_prior, no_ema]}
  source: {enum: [cmu, bvh_dir, synthetic]}
  download:
    type: object
    required: [source, trials]
    properties:
      source: {type: string, minLength: 1}
      index_csv: {type: string}
      timeout_s: {type: number, exclusiveMinimum: 0}
      retries: {type: integer, minimum: 0}
      trials:
        type: array
        minItems: 1
        items:
          type: object
          required: [trial, action, style]
          properties:
            trial: {type: string, pattern: "^[0-9]{1,3}_[0-9]{1,2}$"}
            action: {type: string}
            style: {type: string}
            skeleton: {type: string}
  bvh_dir:
    type: object
    properties:
      root: {type: string}
      labels: {type: string}
      style_map: {type: object, additionalProperties: {type: string}}
      skeleton_aliases: {type: object, additionalProperties: {type: string}}
  synthetic:
    type: object
    required: [clips_per_style, styles, actions, seconds]
    properties:
      clips_per_style: {type: integer, minimum: 1}
      styles: {type: array, items: {type: string}, minItems: 2}
      actions: {type: array, items: {enum: [walk, run]}, minItems: 1}
      seconds: {type: number, exclusiveMinimum: 0}
  windows:
    type: object
    required: [length, stride]
    properties:
      length: {type: integer, minimum: 8}
      stride: {type: integer, minimum: 1}
      per_shard: {type: integer, minimum: 1}
  split:
    type: object
    required: [val, test]
    properties:
      val: {type: number, minimum: 0, maximum: 0.5}
      test: {type: number, minimum: 0, maximum: 0.5}
  resources:
    type: object
    required: [refine_mem_mb, gan_mem_mb]
    properties:
      refine_mem_mb: {type: integer, minimum: 100}
      gan_mem_mb: {type: integer, minimum: 100}
  train:
    type: object
    additionalProperties: false
    description: 'training config: keys and presets in docs/training_config.md and reslgan/presets/*.yaml'
    properties:
      preset:
        enum: [default, paper, ci]
      fps: {type: number}
      refine:
        type: object
        additionalProperties: false
        properties:
          channels: {type: array}
          kernel: {type: integer}
          pool: {type: integer}
          dropout: {type: number}
          upsample:
            enum: [nearest, linear]
          batch_size: {type: integer}
          lr: {type: number}
          epochs:
            oneOf:
            - {type: 'null'}
            - {type: integer, minimum: 1}
          max_steps:
            oneOf:
            - {type: 'null'}
            - {type: integer, minimum: 1}
          val_every: {type: integer}
          checkpoint_every: {type: integer}
          keep_checkpoints: {type: integer}
      generator:
        type: object
        additionalProperties: false
        properties:
          enc_hidden: {type: integer}
          hidden: {type: integer}
          transfer_layers: {type: integer}
          output_init_scale: {type: number}
          keep_root: {type: boolean}
          posture_prior: {enum: [none, speed, plain]}
      discriminator:
        type: object
        additionalProperties: false
        properties:
          channels: {type: integer}
          kernel: {type: integer}
          layers: {type: integer}
          inputs:
            enum: [all, pose]
      gan:
        type: object
        additionalProperties: false
        properties:
          batch_size: {type: integer}
          lr_g: {type: number}
          lr_d: {type: number}
          rmsprop_alpha: {type: number}
          decay_start_epoch: {type: integer}
          lr_gamma: {type: number}
          epochs:
            oneOf:
            - {type: 'null'}
            - {type: integer, minimum: 1}
          max_steps:
            oneOf:
            - {type: 'null'}
            - {type: integer, minimum: 1}
          d_steps: {type: integer}
          adversarial:
            enum: [wgan-gp, bce, hinge]
          gp_weight: {type: number}
          drift_weight: {type: number}
          pairing:
            enum: [random, speed]
          pairing_k: {type: integer}
          ema_decay: {type: number, minimum: 0, exclusiveMaximum: 1}
          adversarial_on:
            enum: [raw, output]
          weights:
            type: object
            additionalProperties: false
            properties:
              adversarial: {type: number}
              refine: {type: number}
              root_velocity: {type: number}
              trajectory: {type: number}
              bone_length: {type: number}
              joint_velocity: {type: number}
              change_acceleration: {type: number}
              foot_contact: {type: number}
              foot_height: {type: number}
          neutral_style: {type: string}
          min_windows_per_style: {type: integer}
          checkpoint_every: {type: integer}
          keep_checkpoints: {type: integer}
      stylize:
        type: object
        additionalProperties: false
        properties:
          refine_window:
            oneOf:
            - {type: 'null'}
            - {type: integer, minimum: 1}
          refine_hop:
            oneOf:
            - {type: 'null'}
            - {type: integer, minimum: 1}
          refine_mode:
            enum: [full, delta, none]
          smooth_sigma_frames: {type: number}
  evaluate:
    type: object
    additionalProperties: false
    description: 'evaluation config: keys and defaults in reslgan/presets/evaluate.yaml'
    properties:
      methods: {type: array}
      split:
        enum: [train, val, test]
      neutral_style: {}
      styles: {}
      max_clips: {}
      fix_feet: {type: boolean}
      traj_window_s: {type: number}
      skating_height_m: {type: number}
      skating_speed_mps: {type: number}
      spectrum_max_hz: {type: number}
      spectrum_bins: {type: integer}
      key_joints: {type: object}
      max_exemplars: {type: integer}
      gram_iterations: {type: integer}
      gram_lr: {type: number}
      gram_content_weight: {type: number}
      gram_style_weight: {type: number}
      strengths: {type: array, items: {type: number, minimum: 0, maximum: 2}}
      pace_table: {type: boolean}
      gram_max_clips: {type: integer}
      classifier_epochs: {type: integer}
      classifier_steps_per_epoch: {type: integer}
      classifier_batch_size: {type: integer}
      classifier_lr: {type: number}
      classifier_patience: {type: integer}
      classifier_width: {type: integer}
      min_style_accuracy: {type: number}
      fmd_max_windows: {type: integer}
      sample_clips: {type: integer}
      sample_gif_methods: {type: array}
      sample_gif_styles: {type: integer}
      gif_seconds: {type: number}
      gif_fps: {type: number}
      gif_dpi: {type: integer}
      report_max_gifs: {type: integer}
      figure_clip: {}
      device: {type: string}
      training_logs: {type: object}
  seeds:
    description: training seeds of the headline table (target results/seeds; the data split keeps `seed`)
    type: array
    minItems: 1
    items: {type: integer, minimum: 0}
  stylize:
    description: "batch stylization by the workflow (target results/stylized): inputs, styles, model variant"
    type: object
    additionalProperties: false
    properties:
      inputs: {type: array, items: {type: string}}
      styles: {oneOf: [{type: "null"}, {type: array, items: {type: string}, minItems: 1}]}
      variant: {type: string}
      skeleton: {type: string}
      fix_feet: {type: boolean}
