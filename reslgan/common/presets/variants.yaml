# GAN variants (the {variant} of the train_gan rule): each is a set of overrides of the training config, so an
# ablation changes exactly the switches it names. docs/training_config.md explains each switch.
full: {}
# the paper's ablations
no_recon:
  gan: {weights: {root_velocity: 0.0, trajectory: 0.0, bone_length: 0.0, joint_velocity: 0.0,
                  change_acceleration: 0.0, foot_contact: 0.0, foot_height: 0.0}}
# the refine net as the previous default had it (R refines the change, refinement loss 5): no longer the default,
# because without it the output skates and jitters less over seeds (docs/results.md)
with_refine:
  gan: {weights: {refine: 5.0}}
  inference: {refine_mode: delta}
# Res-LGAN as published: none of the content switches (root predicted by G, D sees the root velocities, random real
# windows, no foot terms, no low-pass, R(M) as the output, D on M)
baseline:
  generator: {keep_root: false, posture_prior: none}
  discriminator: {inputs: all}
  gan: {pairing: random, adversarial_on: raw, ema_decay: 0.0, posture_from: all,
        weights: {refine: 5.0, foot_contact: 0.0, foot_height: 0.0, posture: 0.0, bone_length: 1000.0}}
  inference: {refine_mode: full, smooth_sigma_frames: 0.0}
# one content switch off at a time
no_keep_root:
  generator: {keep_root: false}
no_pose_d:
  discriminator: {inputs: all}
  gan: {pairing: random}
no_pairing:
  gan: {pairing: random}
no_feet:
  gan: {weights: {foot_contact: 0.0, foot_height: 0.0}}
no_smooth:
  inference: {smooth_sigma_frames: 0.0}
# the posture-style switches, one at a time
no_prior:
  generator: {posture_prior: none}
  gan: {weights: {posture: 0.0}}  # with no prior the posture term would pull the change to none
# 0.3.0's default: the prior measured on all windows, no posture term, the bone term 300 x weaker
no_posture_term:
  gan: {posture_from: all, weights: {posture: 0.0, bone_length: 1000.0}}
no_ema:
  gan: {ema_decay: 0.0}
