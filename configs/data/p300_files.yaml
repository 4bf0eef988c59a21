# A P300 oddball recording in plain files, one per subject and run, in any format MNE reads
# (EDF/BDF, FIF, BrainVision .vhdr, EEGLAB .set), with one annotation per flash: Target or
# NonTarget at the flash onset (other annotations must be listed in paradigm.ignore).
# Layout (change data.source.pattern for another; the suffix picks the reader):
#   ROOT/sub-01/sub-01_run-1_eeg.edf, ROOT/sub-01/sub-01_run-2_eeg.edf, ...
# Usage: python train.py experiment=p300_pca_cnn data=p300_files data.root=PATH \
#            data.source.n_subjects=10 data.source.runs=[1,2,3]
defaults:
  - paradigm: p300    # the thesis' P300 paradigm (Fz, Cz, Pz; Chebyshev I 1-10 Hz; 0-1 s)
  - _self_
name: p300_files
root: ???
source:
  _target_: eegnets.recordings.RecordingFiles
  _convert_: all
  root: ${data.root}
  pattern: "sub-{subject:02d}/sub-{subject:02d}_run-{run}_eeg.edf"
  runs: [1, 2, 3]
  n_subjects: ???     # subjects sub-01 ... sub-NN
  events:
    "*": {Target: target, NonTarget: nontarget}
  channel_types: {}   # e.g. {EOG: eog}: non-EEG channels stay out of the common average
  channel_aliases: {}
paradigm:
  name: p300_files
  resample: true      # any rate -> the decoders' 200 Hz
subjects: null        # null: every subject of the source; or a list, e.g. [1, 2]
split:
  protocol: session   # each file is a "session": run r tests on file r mod n_files; or kfold, loso
  n_folds: 5
  val_fraction: 0.2
  on_missing_class: error  # a held-out unit without a class: error | stratified (k-fold, warned)
batch_size: 64
num_workers: 0
reject_threshold: null
balance_classes: true  # target flashes are a minority: inverse-frequency class weights
