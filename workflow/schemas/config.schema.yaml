$schema: "https://json-schema.org/draft/2020-12/schema"
description: reslgan workflow configuration (config.yaml plus overlays in config/)
type: object
required: [seed, data_dir, results_dir, fps, on_bad_input, data_jobs, gpu, variants, source, windows, split,
           train, resources, evaluate]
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
    items: {enum: [full, no_recon, no_refine]}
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
  train:
    type: object
    description: training config; keys and presets in docs/training_config.md (checked by reslgan.train)
    properties:
      preset: {enum: [default, paper, ci]}
  resources:
    type: object
    required: [refine_mem_mb, gan_mem_mb]
    properties:
      refine_mem_mb: {type: integer, minimum: 100}
      gan_mem_mb: {type: integer, minimum: 100}
  evaluate: {type: object}
