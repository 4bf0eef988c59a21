# @package _global_
# Ablation: the CNN on the filtered MI channels, no CSP ("CNN" row of Table 4.1, MI).
defaults:
  - override /data: synthetic_mi
  - override /model: cnn
experiment_name: mi_cnn
reference:   # thesis Table 4.1, MI, CNN [277]
  source: "Table 4.1 CNN"
  ca: 92.26
  tpr: 0.92
  fpr: 0.04
  kappa: 0.89
