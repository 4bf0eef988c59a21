# @package _global_
# OOGNet at a scale a 2-core CPU trains: the ResNet-18 profile (same split, 128 px input,
# narrower heads), random start, at most 128 training images, batch 4, a few epochs.
# The random start needs a larger SGD step than the thesis' 1e-4 fine-tuning rate.
defaults:
  - oognet
  - _self_
experiment_name: oognet_cpu
data:
  root: ${paths.data_dir}/grasp_sim
  max_train_images: 128
  batch_size: 4
model:
  backbone: resnet18
  pretrained: false
  weights_path: null
  optimizer:
    lr: 1.0e-2
  epochs:
    rpn: 2
    end_to_end: 8
