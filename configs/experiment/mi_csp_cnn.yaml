# @package _global_
# The thesis' MI decoder: CAR, 8-24 Hz, one-vs-rest CSP, CNN (4.3.1.1, 4.3.1.3).
defaults:
  - override /data: synthetic_mi
  - override /model: csp_cnn
experiment_name: mi_csp_cnn
reference:   # thesis Table 4.2, MI classifier (CSP + CNN), average of its 10 subjects
  source: "Table 4.2 Avg"
  ca: 95.58
  tpr: 0.96
  fpr: 0.05
  kappa: 0.91
  ct_s: 0.576
