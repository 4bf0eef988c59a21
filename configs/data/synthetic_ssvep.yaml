# Synthetic SSVEP (eegnets.synthetic.SyntheticSSVEP): 10 subjects x 5 sessions x 30 gazes.
defaults:
  - paradigm: ssvep
  - _self_
name: synthetic_ssvep
source:
  _target_: eegnets.synthetic.SyntheticSSVEP
  n_subjects: 10
  n_sessions: 5
  trials_per_session: 30
  frequencies_hz: [7.0, 10.0, 12.0]
  snr: 0.3
  seed: 0
subjects: null
split:
  protocol: session  # session | kfold | loso (leave one subject out; runs are then seeds)
  n_folds: 5
  val_fraction: 0.2
  on_missing_class: error  # a held-out unit without a class: error | stratified (k-fold, warned)
batch_size: 32
num_workers: 0
reject_threshold: null
balance_classes: false
