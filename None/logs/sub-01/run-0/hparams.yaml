ch_names:
- Fz
- Cz
- Pz
class_names:
- nontarget
- target
sfreq: 200.0
n_times: 201
n_components: 2
net:
  n_filters:
  - 8
  - 16
  - 32
  kernel_time:
  - 11
  - 7
  - 5
  pool_time:
  - 4
  - 4
  - 4
  kernel_chans: 1
  hidden:
  - 64
  dropout: 0.5
reject_threshold: null
class_weights:
- 0.625
- 2.5
paradigm:
  name: p300
  classes:
  - nontarget
  - target
  event_map:
    nontarget: nontarget
    target: target
  picks:
  - Fz
  - Cz
  - Pz
  tmin_s: 0.0
  tmax_s: 1.0
  sfreq: 200.0
  resample: false
  band:
    l_freq: 1.0
    h_freq: 10.0
    ftype: cheby1
    order: 4
    rp_db: 0.5
    rs_db: 60.0
    causal: true
