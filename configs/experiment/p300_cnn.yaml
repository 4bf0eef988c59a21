# @package _global_
# Ablation: the CNN on the filtered P300 channels, no PCA ("CNN" row of Table 4.1, P300).
defaults:
  - override /data: synthetic_p300
  - override /model: cnn
experiment_name: p300_cnn
model:
  net:
    pool_time: [4, 4, 4]
trainer:
  max_epochs: 15
reference:   # thesis Table 4.1, P300, CNN [277]
  source: "Table 4.1 CNN"
  ca: 93.95
  tpr: 0.90
  fpr: 0.04
  kappa: 0.90
