# PhysioNet EEG Motor Movement/Imagery (EEGMMIDB): 109 subjects, 64 channels at 160 Hz
# (three at 128 Hz), EDF+ files S001/S001R04.edf ... Imagery runs: 4, 8, 12 (T1 left fist,
# T2 right fist) and 6, 10, 14 (T1 both fists, T2 both feet); T0 is rest in every run.
# Usage: python train.py data=physionet_mi data.root=/path/to/eegmmidb data.subjects=[1,2]
# A split unit must hold every class, and no file holds left, right and feet, so `sessions`
# pairs each left/right run with the feet run recorded next to it: 3 sessions of about 23
# trials (7 or 8 each of left, right, feet), run r tests on session r mod 3 and trains on the
# other two (runs: null -> 3 runs). data.source.sessions=null makes each file a unit, which the
# split refuses (it names the file and the missing class) unless
# data.split.on_missing_class=stratified.
defaults:
  - paradigm: mi      # the thesis' MI paradigm, adapted below
  - _self_
name: physionet_mi
root: ???
source:
  _target_: eegnets.recordings.RecordingFiles
  _convert_: all
  root: ${data.root}
  pattern: "S{subject:03d}/S{subject:03d}R{run:02d}.edf"
  runs: [4, 6, 8, 10, 12, 14]
  n_subjects: 109
  events:
    "4": {T0: rest, T1: left, T2: right}
    "8": {T0: rest, T1: left, T2: right}
    "12": {T0: rest, T1: left, T2: right}
    "6": {T0: rest, T1: both_fists, T2: feet}
    "10": {T0: rest, T1: both_fists, T2: feet}
    "14": {T0: rest, T1: both_fists, T2: feet}
  strip_channel_chars: "."     # "C3.." -> "C3", "Fc5." -> "FC5"
  sessions:                    # session -> its runs: the files of one unit of the session split
    "1": [4, 6]
    "2": [8, 10]
    "3": [12, 14]
paradigm:
  name: physionet_mi
  ignore: [rest, both_fists]   # add rest to classes/event_map for a 4-class decoder
  resample: true               # 160 Hz -> the decoders' 200 Hz (thesis 2.5.1)
subjects: null       # null: every subject of the source; or a list, e.g. [1, 2]
split:
  protocol: session  # run r tests on session r mod 3 (source.sessions); or kfold, loso
  n_folds: 5
  val_fraction: 0.2
  on_missing_class: error  # a held-out unit without a class: error | stratified (k-fold, warned)
batch_size: 32
num_workers: 0
reject_threshold: 0.5  # "no MI" unless a class probability exceeds 0.5 (4.3.1.3)
balance_classes: false
