# ICA (scikit-learn FastICA, unmixing of the training samples) + the CNN of Fig. 4.2:
# the "ICA + CNN" row of Table 4.1 (P300).
defaults:
  - cnn
  - _self_
name: ICA+CNN
projection:
  _target_: eegnets.features.ica.ICAProjection
  n_components: null   # all channels
  max_iter: 500
  random_state: 0
net:
  pool_time: [4, 4, 4]
