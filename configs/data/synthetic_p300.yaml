# Synthetic P300 oddball (eegnets.synthetic): 10 subjects x 5 sessions x 30 selections of
# one target among 5 flashed objects, 3 repetitions, 0.5 s apart (Algorithm 3, 4.5.2).
# Default snr=1.5 puts a shrinkage-LDA reference near 0.8 balanced accuracy.
defaults:
  - paradigm: p300
  - _self_
name: synthetic_p300
source:
  _target_: eegnets.synthetic.SyntheticP300
  n_subjects: 10
  n_sessions: 5
  trials_per_session: 30
  n_objects: 5
  n_repetitions: 3
  soa_s: 0.5
  latency_s: 0.36      # mean P300 latency (Table 2.6)
  snr: 1.5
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
balance_classes: true   # 1 target in 5 flashes: inverse-frequency class weights
