# @package _global_
# OOGNet at a scale a 2-core CPU trains in well under an hour: the ResNet-18 profile (same
# split, 128 px input, narrower heads, 32 sampled ROIs per image), random start, 192 training
# images, batch 4, 2 + 10 epochs (576 optimiser steps).
# The thesis' SGD at 1e-4 fine-tunes ImageNet weights (4.6.3); from a random start and with
# ~600 steps it barely moves (SGD 1e-2: test mAPg 1 % after 320 steps), so this profile
# uses AdamW at 1e-3 with a 50-step warm-up, divided by 10 after 450 steps (ours).
defaults:
  - oognet
  - override /model/oognet_profile: resnet18
  - _self_
experiment_name: oognet_cpu
data:
  root: ${paths.data_dir}/grasp_sim
  max_train_images: 192
  batch_size: 4
  num_workers: 2   # augmentation (~0.3 s per image) overlaps the optimiser step
model:
  pretrained: false
  weights_path: null
  profile:
    rois_per_image: 32
  optimizer:
    name: adamw
    lr: 1.0e-3
    weight_decay: 1.0e-4
    warmup_iters: 50
    lr_step_iters: 450
  epochs:
    rpn: 2
    end_to_end: 10
