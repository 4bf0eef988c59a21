# BCI Competition IV dataset 2a (BNCI 2014-001): 9 subjects, 22 EEG + 3 EOG channels at
# 250 Hz, GDF files A01T.gdf (training session) and A01E.gdf (evaluation session). Cues:
# 769 left hand, 770 right hand, 771 feet, 772 tongue; evaluation cues are 783 (unknown),
# their classes come from true_labels/A01E.mat (classlabel 1-4).
# Usage: python train.py data=bnci2014_001 data.root=/path/to/bciiv2a runs=2
# (run 0 tests on the T session after training on E, run 1 trains on T and tests on E).
defaults:
  - paradigm: mi      # the thesis' MI paradigm, adapted below
  - _self_
name: bnci2014_001
root: ???
source:
  _target_: eegnets.recordings.RecordingFiles
  _convert_: all
  root: ${data.root}
  pattern: "A{subject:02d}{run}.gdf"
  runs: [T, E]
  n_subjects: 9
  events:
    "*": {"769": left, "770": right, "771": feet, "772": tongue}
  channel_types: {EOG-left: eog, EOG-central: eog, EOG-right: eog}
  channel_aliases:   # the dataset's electrode order (its description, Fig. 3)
    EEG-Fz: Fz
    EEG-0: FC3
    EEG-1: FC1
    EEG-2: FCz
    EEG-3: FC2
    EEG-4: FC4
    EEG-5: C5
    EEG-C3: C3
    EEG-6: C1
    EEG-Cz: Cz
    EEG-7: C2
    EEG-C4: C4
    EEG-8: C6
    EEG-9: CP3
    EEG-10: CP1
    EEG-11: CPz
    EEG-12: CP2
    EEG-13: CP4
    EEG-14: P1
    EEG-Pz: Pz
    EEG-15: P2
    EEG-16: POz
  labels:
    pattern: "true_labels/A{subject:02d}{run}.mat"
    placeholder: "783"
    names: {1: left, 2: right, 3: feet, 4: tongue}
    runs: [E]
paradigm:
  name: bnci2014_001
  # trial start, rejected-trial and eye-movement markers, eyes open/closed, new run
  ignore: [tongue, "768", "1023", "1072", "276", "277", "32766"]
  picks: [C3, C4, Cz, CP3, CP4, Pz]   # the montage has no P3/P4: nearest parietal sites
  resample: true                      # 250 Hz -> 200 Hz
subjects: null       # null: every subject of the source; or a list, e.g. [1, 2]
split:
  protocol: session  # each file is a "session": run r tests on file r mod n_files; or kfold, loso
  n_folds: 5
  val_fraction: 0.2
  on_missing_class: error  # a held-out unit without a class: error | stratified (k-fold, warned)
batch_size: 32
num_workers: 0
reject_threshold: 0.5  # "no MI" unless a class probability exceeds 0.5 (4.3.1.3)
balance_classes: false
