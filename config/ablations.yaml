# Overlay (after config/shared.yaml): the ablation table. Every GAN variant of reslgan/common/presets/variants.yaml on the
# same data and refine net, evaluated side by side in results/ablations/eval. About 75 min on 2 cores.
#   snakemake -j2 results/ablations/eval --configfile config/shared.yaml config/ablations.yaml
results_dir: results/ablations
variants: [full, no_recon, with_refine, no_prior, no_ema, baseline, no_keep_root, no_pose_d, no_pairing, no_feet, no_smooth]
evaluate:
  methods: [reslgan, no_recon, with_refine, no_prior, no_ema, baseline, no_keep_root, no_pose_d, no_pairing, no_feet, no_smooth,
            identity]
  sample_gif_methods: [reslgan, baseline]
