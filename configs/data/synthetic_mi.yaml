# Synthetic motor imagery (eegnets.synthetic): 10 subjects x 5 sessions x 30 trials, the
# thesis' montage at 200 Hz (2.4, 2.5.1) and training protocol (4.5.2).
# Defaults snr=1.0, erd_depth=0.7 put a one-vs-rest CSP + LDA reference at about 81 % for
# 3 classes (63-93 % across subjects; see README), like published decoders on real data.
defaults:
  - paradigm: mi
  - _self_
name: synthetic_mi
source:
  _target_: eegnets.synthetic.SyntheticMotorImagery
  n_subjects: 10
  n_sessions: 5
  trials_per_session: 30
  classes: [left, right, feet]
  snr: 1.0
  erd_depth: 0.7
  seed: 0            # which synthetic population; independent of the training seed
subjects: null       # null: every subject of the source; or a list, e.g. [1, 2]
split:
  protocol: session  # session (4:1, run r holds out session r mod 5) | kfold | loso (leave
                     # one subject out: each subject tested once, runs are then seeds)
  n_folds: 5
  val_fraction: 0.2  # share of the training trials used to pick the best checkpoint
  on_missing_class: error  # a held-out unit without a class: error | stratified (k-fold, warned)
batch_size: 32
num_workers: 0
reject_threshold: 0.5  # "no MI" unless a class probability exceeds 0.5 (4.3.1.3)
balance_classes: false
