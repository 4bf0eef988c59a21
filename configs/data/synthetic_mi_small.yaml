# Small-data synthetic motor imagery: one subject of a public MI dataset such as PhysioNet
# EEGMMIDB (left / right / feet imagery, about 23 trials per class over 3 runs), the regime
# where real users are. Same generator as synthetic_mi, with 3 sessions x 23 trials
# (np.resize of the 3 classes: 8 left, 8 right, 7 feet per session -> 24 / 24 / 21),
# about three times the blinks of the default (EEGMMIDB subjects blink freely), and
# session-to-session drift: per-session channel gains, ERD depth and spatial patterns
# (SyntheticEEG.session_drift). Published pipelines for EEGMMIDB use 0.5-2.5 s windows:
#   python scripts/bench_mi_references.py --data synthetic_mi_small --protocol kfold \
#       --tmin 0.5 --tmax 2.5
defaults:
  - synthetic_mi
  - _self_
name: synthetic_mi_small
source:
  n_sessions: 3
  trials_per_session: 23
  session_drift: 0.3
  background:
    blink_rate_hz: 0.4
    blink_uv: 120.0
split:
  protocol: kfold    # 3 sessions of 23 trials: stratified 5-fold within subject
