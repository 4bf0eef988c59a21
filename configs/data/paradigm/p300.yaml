# P300 paradigm of the thesis (4.3.1.2, Algorithm 3): classes, channels, filter, window.
name: p300
classes: [nontarget, target]
event_map: {nontarget: nontarget, target: target}
ignore: [fixation, cue]
picks: [Fz, Cz, Pz]                  # P300 channels (2.4, 4.5.1)
tmin_s: 0.0
tmax_s: 1.0                          # the causal filter delays the P300 by ~0.1-0.2 s
sfreq: 200.0
resample: false
band:                                # Chebyshev type I 1-10 Hz (4.3.1.2)
  l_freq: 1.0
  h_freq: 10.0
  ftype: cheby1
  order: 4
  rp_db: 0.5
  rs_db: 60.0
  causal: true
