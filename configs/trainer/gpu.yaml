defaults:
  - cpu
  - _self_
accelerator: gpu
devices: 1
deterministic: false
