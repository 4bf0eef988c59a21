# @package _global_
# Ablation of the angle output (4.4.3): oognet_cpu with the grasp angle coded as FCGN codes it
# with oriented anchors (Zhou et al. 2018): a score per 30° orientation bin (cross-entropy) and
# an offset within each bin (smooth L1 on the target bin's), instead of one regressed θ.
defaults:
  - oognet_cpu
  - _self_
experiment_name: oognet_cpu_angle_bins
model:
  angle_encoding: bins
  angle_bins: 6
