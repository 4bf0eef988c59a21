runner: oognet.training.grasp.run_grasp_experiment
experiment_name: oognet_cpu
seed: 0
runs: null
num_threads: 2
reference:
  source: Table 4.4 OOGNet (RGB-D)
  mapg: 80.4
  fps: 11.1
data:
  name: grasp
  root: data/grasp_sim_mapg
  train_fraction: 0.8
  val_fraction: 0.1
  max_train_images: 192
  batch_size: 4
  num_workers: 2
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
  backbone: resnet18
  profile:
    min_size: 128
    max_size: 192
    anchor_sizes:
    - 16.0
    - 32.0
    - 64.0
    box_reduced_channels: 64
    box_representation: 256
    grasp_hidden:
    - 256
    - 256
    rpn_post_nms_top_n:
    - 300
    - 100
    rois_per_image: 32
    detections_per_image: 100
    stream_stride: 8
  name: OOGNet
  pretrained: false
  weights_path: null
  anchor_sizes: profile
  angle_encoding: angle
  angle_bins: 6
  box_head: mlp
  grasp_output: per_class
  loss:
    box_weight: 1.0
    grasp_weight: 1.0
    grasp_target: nearest
  optimizer:
    name: adamw
    lr: 0.001
    momentum: 0.9
    weight_decay: 0.0001
    lr_step_iters: 450
    lr_gamma: 0.1
    warmup_iters: 50
  epochs:
    rpn: 2
    end_to_end: 6
trainer:
  _target_: lightning.pytorch.Trainer
  accelerator: cpu
  devices: 1
  max_epochs: 40
  fast_dev_run: false
  deterministic: false
  enable_progress_bar: true
  enable_model_summary: false
  num_sanity_val_steps: 0
  log_every_n_steps: 1
logger:
  _target_: lightning.pytorch.loggers.CSVLogger
  save_dir: /work/main/outputs/oognet_cpu_mapg/run/logs
paths:
  root_dir: .
  data_dir: ./data
  output_dir: /work/main/outputs/oognet_cpu_mapg/run
