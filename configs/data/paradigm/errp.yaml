# ErrP paradigm (1.3.2, 3.3.2): error vs correct robot actions; frontocentral/centroparietal
# channels Fz, Cz, Pz.
name: errp
classes: [correct, error]
event_map: {correct: correct, error: error}
ignore: [fixation]
picks: [Fz, Cz, Pz]
tmin_s: 0.0
tmax_s: 0.8
sfreq: 200.0
resample: false
band:
  l_freq: 1.0
  h_freq: 10.0
  ftype: cheby1
  order: 4
  rp_db: 0.5
  causal: true
