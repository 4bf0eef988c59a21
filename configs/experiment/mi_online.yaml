# @package _global_
# The MI decoder of the online system (4.2, Algorithm 2; 4.5.3): the thesis' CSP + CNN with a
# fourth class, rest, so that "no MI" is a decision of the decoder (the online system adds
# its own confidence threshold, system.online), on a 2 s window (0.5-2.5 s after the cue):
# 4.5.3 decides on 1 s, which this decoder reads less accurately (docs/online.md).
defaults:
  - override /data: synthetic_mi
  - override /model: csp_cnn
experiment_name: mi_online
runs: 1
data:
  reject_threshold: null  # CA is the argmax's; "unsure" is decided online
  source:
    classes: [left, right, feet, rest]
  paradigm:
    classes: [left, right, feet, rest]
    event_map: {left: left, right: right, feet: feet, rest: rest}
    ignore: [fixation]
    tmin_s: 0.5
    tmax_s: 2.5
reference: null
