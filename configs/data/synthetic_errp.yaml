# Synthetic ErrP (eegnets.synthetic.SyntheticErrP): 10 subjects x 5 sessions x 30 trials of 5 actions.
defaults:
  - paradigm: errp
  - _self_
name: synthetic_errp
source:
  _target_: eegnets.synthetic.SyntheticErrP
  n_subjects: 10
  n_sessions: 5
  trials_per_session: 30
  error_rate: 0.3
  snr: 0.8
  seed: 0
subjects: null
split:
  protocol: session  # session | kfold | loso (leave one subject out; runs are then seeds)
  n_folds: 5
  val_fraction: 0.2
  on_missing_class: error  # a held-out unit without a class: error | stratified (k-fold, warned)
batch_size: 64
num_workers: 0
reject_threshold: null
balance_classes: true
