# BNCI 2014-009 P300 speller (Arico et al. 2014) through MOABB's BNCI2014_009: 10 subjects,
# 16 channels (Fz, FCz, Cz, CPz, Pz, Oz, F3, F4, C3, C4, CP3, CP4, P3, P4, PO7, PO8) at
# 256 Hz, 3 sessions; rows/columns of a 6x6 matrix flash every 250 ms, 1 target in 6.
# Needs `pip install -e '.[moabb]'` and the dataset's files in MOABB's data folder (on a
# machine without network access MOABB cannot fetch them).
# Usage: python train.py experiment=p300_pca_cnn data=bnci2014_009 data.subjects=[1]
# MOABB names the events Target and NonTarget; each session x run is one unit of the split.
defaults:
  - paradigm: p300    # the thesis' P300 paradigm (Fz, Cz, Pz; Chebyshev I 1-10 Hz; 0-1 s)
  - _self_
name: bnci2014_009
source:
  _target_: eegnets.recordings.MoabbRecordings
  dataset: BNCI2014_009
  subject_ids: null   # null: all 10 subjects; data.subjects picks the ones evaluated
  channel_aliases: {}
paradigm:
  name: bnci2014_009
  event_map: {Target: target, NonTarget: nontarget}
  resample: true      # 256 Hz -> the decoders' 200 Hz
subjects: null
split:
  protocol: session   # session | kfold | loso (leave one subject out; runs are then seeds)
  n_folds: 5
  val_fraction: 0.2
  on_missing_class: error  # a held-out unit without a class: error | stratified (k-fold, warned)
batch_size: 64
num_workers: 0
reject_threshold: null
balance_classes: true  # 1 target in 6 flashes: inverse-frequency class weights
