# SSVEP paradigm (2.4.2): gaze at a 7, 10 or 12 Hz source; occipital channels O1, O2 (2.4).
name: ssvep
classes: [7Hz, 10Hz, 12Hz]
event_map: {7Hz: 7Hz, 10Hz: 10Hz, 12Hz: 12Hz}
ignore: [fixation]
picks: [O1, O2]
tmin_s: 0.5
tmax_s: 3.5
sfreq: 200.0
resample: false
band:                 # keeps the fundamentals and two harmonics (up to 36 Hz)
  l_freq: 5.0
  h_freq: 40.0
  ftype: butter
  order: 4
  causal: true
