# Overlay: the paper's training settings (RMSprop lr 1e-5, G's lr decays after epoch 200, 400 epochs,
# Adam 1e-5 for the refine net, larger networks). Meant for a GPU: `snakemake -j2 results/eval --resources gpu=1
# --configfile config/paper.yaml`. All values: docs/training_config.md.
train:
  preset: paper
resources:
  refine_mem_mb: 3500
  gan_mem_mb: 3500
