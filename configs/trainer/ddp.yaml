# Lightning DDP across GPUs and nodes: `trainer=ddp trainer.devices=4 trainer.num_nodes=2`.
defaults:
  - gpu
  - _self_
strategy: ddp
devices: auto
num_nodes: 1
sync_batchnorm: true
