# @package _global_
# ICA + CNN for P300 ("ICA + CNN" row of Table 4.1).
defaults:
  - override /data: synthetic_p300
  - override /model: ica_cnn
experiment_name: p300_ica_cnn
trainer:
  max_epochs: 15
reference:   # thesis Table 4.1, P300, ICA [280] + CNN
  source: "Table 4.1 ICA + CNN"
  ca: 95.12
  tpr: 0.91
  fpr: 0.04
  kappa: 0.90
