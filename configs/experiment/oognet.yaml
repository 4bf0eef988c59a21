# @package _global_
# OOGNet as the thesis trains it (4.4, 4.6.2-4.6.3): two-stream ResNet-101 from ImageNet
# weights (model.weights_path must exist, or model.pretrained=false), batch 16, 30 epochs
# end to end after the RPN stage, on the rendered dataset (data.root). Use trainer=gpu.
defaults:
  - override /data: grasp
  - override /model: oognet
runner: oognet.training.grasp.run_grasp_experiment
experiment_name: oognet
trainer:
  enable_progress_bar: true   # one bar per epoch of each stage
  # Deterministic algorithms make CPU BatchNorm ~7x slower and torchvision's RoIAlign backward
  # has none on CUDA: grasp runs are seeded (seed_everything) but not bit-identical.
  deterministic: false
reference:   # thesis Table 4.4
  source: "Table 4.4 OOGNet (RGB-D)"
  mapg: 80.4
  fps: 11.1
