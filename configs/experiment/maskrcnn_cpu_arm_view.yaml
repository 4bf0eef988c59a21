# @package _global_
# The CPU Mask R-CNN (experiment=maskrcnn_cpu) fine-tuned on the arm camera's own selection
# views (system.grasping.arm_view_dataset), the view the robot detects its target in (4.3.2).
# The generator's top-down frames and the arm's tilted ones differ (the robot's body, the
# table's edge, smaller and foreshortened objects), and the top-down detector misses objects
# there. Starts from the trained top-down model (model.init_from), AdamW 2e-4, 4 epochs or
# 30 minutes; the run's row holds the starting model's scores on the same test split
# (start_*) beside the fine-tuned ones (test_*).
# Data: python scripts/make_arm_view_dataset.py --out data/grasp_arm_view --n-images 600
# (456 train, 24 validation, 120 held-out test frames).
defaults:
  - maskrcnn_cpu
  - _self_
experiment_name: maskrcnn_cpu_arm_view
trainer:
  max_time: "00:00:30:00"
data:
  root: ${paths.data_dir}/grasp_arm_view
model:
  init_from: ${paths.root_dir}/outputs/maskrcnn_cpu/run/maskrcnn.pt
  optimizer:
    lr: 2.0e-4
    warmup_iters: 20
    lr_step_iters: 350
  epochs: 4
