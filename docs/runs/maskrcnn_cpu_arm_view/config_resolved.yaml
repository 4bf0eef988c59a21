runner: oognet.training.maskrcnn.run_maskrcnn_experiment
experiment_name: maskrcnn_cpu_arm_view
seed: 0
runs: null
num_threads: 1
reference:
  source: 4.7.4 Mask R-CNN detection time
  detection_s: 0.1
data:
  name: grasp
  root: ./data/grasp_arm_view
  train_fraction: 0.8
  val_fraction: 0.05
  max_train_images: null
  batch_size: 4
  num_workers: 0
  augment:
    rotation_deg: 180.0
    translation_frac: 0.1
    background_prob: 0.5
    background_strength:
    - 0.3
    - 0.8
    hue_deg: 10.0
    saturation:
    - 0.7
    - 1.3
    illumination:
    - 0.7
    - 1.3
    rgb_noise_std: 5.0
    depth_noise_std_m: 0.002
model:
  name: MaskRCNN
  backbone: resnet18
  pretrained: false
  weights: coco
  weights_path: null
  init_from: ./outputs/maskrcnn_cpu/run/maskrcnn.pt
  norm: null
  trainable_layers: null
  min_size: 240
  max_size: 320
  detections_per_img: 20
  mask_threshold: 0.5
  fpn_channels: 128
  anchor_sizes:
  - 12
  - 24
  - 48
  - 96
  - 192
  box_head_size: 512
  mask_head_channels: 128
  rpn_proposals_train: 300
  rpn_proposals_test: 150
  roi_samples: 128
  optimizer:
    name: adamw
    lr: 0.0002
    momentum: 0.0
    weight_decay: 0.0001
    lr_step_iters: 350
    lr_gamma: 0.1
    warmup_iters: 20
  epochs: 4
trainer:
  _target_: lightning.pytorch.Trainer
  accelerator: cpu
  devices: 1
  max_epochs: 40
  fast_dev_run: false
  deterministic: true
  enable_progress_bar: false
  enable_model_summary: false
  num_sanity_val_steps: 0
  log_every_n_steps: 1
  max_time: 00:00:30:00
logger:
  _target_: lightning.pytorch.loggers.CSVLogger
  save_dir: /work/main/outputs/maskrcnn_cpu_arm_view/run/logs
paths:
  root_dir: .
  data_dir: ./data
  output_dir: /work/main/outputs/maskrcnn_cpu_arm_view/run
