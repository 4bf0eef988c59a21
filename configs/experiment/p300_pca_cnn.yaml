# @package _global_
# The thesis' P300 decoder: CAR, Chebyshev I 1-10 Hz, PCA, CNN (4.3.1.2, 4.3.1.3).
defaults:
  - override /data: synthetic_p300
  - override /model: pca_cnn
experiment_name: p300_pca_cnn
trainer:
  max_epochs: 15
reference:   # thesis Table 4.2, P300 classifier (PCA + CNN), average of its 10 subjects
  source: "Table 4.2 Avg"
  ca: 96.30
  tpr: 0.91
  fpr: 0.03
  kappa: 0.90
  ct_s: 0.151
