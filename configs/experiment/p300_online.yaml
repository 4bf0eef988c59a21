# @package _global_
# The P300 decoder of the online system (Algorithm 3): the thesis' PCA + CNN, one checkpoint
# per subject (one run), the flashes' 1 s window of 4.5.3.
defaults:
  - p300_pca_cnn
  - _self_
experiment_name: p300_online
runs: 1
