# Motor-imagery paradigm of the thesis (4.3.1.1, 4.5.2): classes, channels, filter, window.
name: mi
classes: [left, right, feet]
event_map: {left: left, right: right, feet: feet}
ignore: [fixation, rest]
picks: [C3, C4, Cz, P3, P4, Pz]      # MI channels (2.4)
tmin_s: 0.5                          # window after the cue
tmax_s: 3.5
sfreq: 200.0
resample: false
band:                                # 8-24 Hz band-pass (4.3.1.1), elliptic as in 2.4.3.1
  l_freq: 8.0
  h_freq: 24.0
  ftype: ellip
  order: 3                           # scipy N=3 -> 6th-order band-pass
  rp_db: 1.0
  rs_db: 60.0
  causal: true                       # same filter as online (StreamingFilter)
