# The paper's training settings (lr 1e-5, RMSprop, G's lr decays after epoch 200, 400 epochs, bigger networks),
# for a GPU. The content switches of the default preset stay on; variant `baseline` turns them off.
base: default
refine: {channels: [256, 256], dropout: 0.2, lr: 1.0e-5, epochs: 300, max_steps: null, val_every: 1000,
         checkpoint_every: 2000}
generator: {enc_hidden: 512, hidden: 256}
discriminator: {channels: 256, layers: 3}
gan: {lr_g: 1.0e-5, lr_d: 1.0e-5, decay_start_epoch: 200, lr_gamma: 0.99, epochs: 400, max_steps: null, d_steps: 5,
      checkpoint_every: 2000}
