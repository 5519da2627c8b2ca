# Preset `paper`, a workflow overlay: the paper's training settings (RMSprop lr 1e-5, G's lr decays after epoch
# 200, 400 epochs, Adam 1e-5 for the refine net, bigger networks), for a GPU:
# `snakemake -j2 results/eval --resources gpu=1 --configfile config/paper.yaml` (config/paper.yaml is a link to this
# file). Its `train` section is also the training preset `paper`, over default.yaml; the content switches of the
# default preset stay on (variant `baseline` turns them off). All values: docs/training_config.md.
train:
  refine: {channels: [256, 256], dropout: 0.2, lr: 1.0e-5, epochs: 300, max_steps: null, val_every: 1000,
           checkpoint_every: 2000}
  generator: {enc_hidden: 512, hidden: 256}
  discriminator: {channels: 256, layers: 3}
  gan: {lr_g: 1.0e-5, lr_d: 1.0e-5, decay_start_epoch: 200, lr_gamma: 0.99, epochs: 400, max_steps: null, d_steps: 5,
        checkpoint_every: 2000, select_every: 2000}
resources:
  refine_mem_mb: 3500
  gan_mem_mb: 3500
