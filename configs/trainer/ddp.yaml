# Lightning DDP: one process per device, gradients averaged over the processes every step.
#   GPUs:   trainer=ddp trainer.devices=4              (trainer.num_nodes=2: across nodes)
#   CPU:    trainer=ddp trainer.accelerator=cpu trainer.devices=2 trainer.sync_batchnorm=false
#           (gloo backend; PyTorch's SyncBatchNorm runs on GPUs only)
# Lightning starts ranks 1..N-1 as copies of the command line writing into the same run
# folder (under SLURM, the cluster starts them: configs/hydra/launcher/submitit_slurm.yaml);
# every rank runs the whole experiment, evaluation gathers all ranks' outputs, and only rank
# zero writes the run's files.
defaults:
  - gpu
  - _self_
strategy: ddp      # backend nccl on GPUs, gloo on the CPU (Lightning's choice)
devices: auto      # every visible GPU; under SLURM: hydra.launcher.tasks_per_node
num_nodes: 1
sync_batchnorm: true
