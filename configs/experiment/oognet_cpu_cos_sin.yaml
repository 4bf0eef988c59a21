# @package _global_
# Ablation of the angle target (4.4.3): oognet_cpu with the grasp angle coded as
# (cos 2θ, sin 2θ), continuous and the same for θ and θ + π, instead of θ with a loss modulo π.
defaults:
  - oognet_cpu
  - _self_
experiment_name: oognet_cpu_cos_sin
model:
  angle_encoding: cos_sin
