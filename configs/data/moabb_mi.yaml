# A MOABB motor-imagery dataset (needs `pip install -e '.[moabb]'` and the dataset's files in
# MOABB's data folder: on a machine without network access MOABB cannot fetch them).
# Usage: python train.py data=moabb_mi data.source.dataset=BNCI2014_001 runs=2
# MOABB names the events left_hand, right_hand, feet, tongue; each session x run is one unit
# of the session split.
defaults:
  - paradigm: mi
  - _self_
name: moabb_mi
source:
  _target_: eegnets.recordings.MoabbRecordings
  dataset: BNCI2014_001
  subject_ids: null
  channel_aliases: {}
paradigm:
  name: moabb_mi
  event_map: {left_hand: left, right_hand: right, feet: feet}
  ignore: [tongue]
  picks: [C3, C4, Cz, CP3, CP4, Pz]   # BNCI2014_001 has no P3/P4; adapt for other datasets
  resample: true
subjects: null
split:
  protocol: session  # session | kfold | loso (leave one subject out; runs are then seeds)
  n_folds: 5
  val_fraction: 0.2
  on_missing_class: error  # a held-out unit without a class: error | stratified (k-fold, warned)
batch_size: 32
num_workers: 0
reject_threshold: 0.5
balance_classes: false
