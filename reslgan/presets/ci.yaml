# Seconds per stage: tiny networks and a few steps, for CI and the test suite (not for quality).
base: default
refine: {channels: [16, 16], batch_size: 8, epochs: 2, max_steps: 10, val_every: 5, checkpoint_every: 5}
generator: {enc_hidden: 16, hidden: 16}
discriminator: {channels: 16}
gan: {batch_size: 8, lr_g: 1.0e-3, lr_d: 1.0e-3, decay_start_epoch: 1, epochs: 2, max_steps: 10, checkpoint_every: 5,
      min_windows_per_style: 1}
