# @package _global_
# Ablation of the grasp output (4.4.2): oognet_cpu with the grasp branch's three FC layers run
# on every cell of the trunk's 7×7 map (1×1 convs) instead of the average-pooled vector: per cell
# a quality and one grasp, the grasp of the best cell kept, as GR-ConvNet keeps its best pixel.
# Each cell regresses the object's rectangle whose centre falls in it; one grasp for all classes.
defaults:
  - oognet_cpu
  - _self_
experiment_name: oognet_cpu_grasp_cells
model:
  grasp_output: cells
