# @package _global_
# The OOGNet that led Faster R-CNN + GR-ConvNet at all five seeds of Table 4.4 at CPU scale
# (README, "What the CPU runs show"): oognet_cpu with three of its ablations together, the deep
# class/box head (model.box_head=resnet), the stride-4 merged map (model.profile.stream_stride)
# and a grasp per cell of the 7×7 trunk map (oognet_cpu_grasp_cells). Not the thesis' design.
defaults:
  - oognet_cpu_grasp_cells
  - _self_
experiment_name: oognet_cpu_deep_head_stride4_cells
model:
  box_head: resnet
  profile:
    stream_stride: 4
