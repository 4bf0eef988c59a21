# PCA (eq. 4.2) + the CNN of Fig. 4.2 (P300 dimensions).
defaults:
  - cnn
  - _self_
name: PCA+CNN
projection:
  _target_: eegnets.projections.SpatialPCA
  n_components: 2     # K eigenvectors of the 3 P300 channels
  fit_on: evoked      # eigenvectors of the class-average ERPs (see SpatialPCA)
net:
  pool_time: [4, 4, 4]
