# One-vs-rest CSP (eq. 4.1) + the CNN of Fig. 4.2 (MI dimensions).
defaults:
  - cnn
  - _self_
name: CSP+CNN
projection:
  _target_: eegnets.projections.OneVsRestCSP
  n_filters: 2        # per class: L = 2 x 3 = 6 spatial filters
  reg: null
