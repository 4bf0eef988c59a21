# Sends each job of a sweep to SLURM through submitit (pip install hydra-submitit-launcher):
#   python train.py -m experiment=oognet trainer=gpu seed=0,1,2 hydra/launcher=submitit_slurm \
#     hydra.launcher.partition=gpu
# Every key of the plugin's SlurmQueueConf is set here, so this file is the whole launcher
# config (it takes the place of the plugin's own `submitit_slurm`). Override any of them on the
# command line: hydra.launcher.timeout_min=600. Jobs run in ${hydra.sweep.dir}/<job number>/.
# For DDP inside a job, one task per device: trainer=ddp trainer.devices=4 trainer.num_nodes=2
#   hydra.launcher.tasks_per_node=4 hydra.launcher.gpus_per_node=4 hydra.launcher.nodes=2
# (Lightning reads the ranks from SLURM and stops if ntasks-per-node differs from devices).
_target_: hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher
submitit_folder: ${hydra.sweep.dir}/.submitit/%j   # sbatch scripts and each job's logs
timeout_min: 240        # wall-clock limit of a job, minutes (OOGNet's thesis run: ~hours on a GPU)
partition: null         # null: the cluster's default partition
gpus_per_node: 1        # 0 for the EEG decoders (trainer=cpu)
tasks_per_node: 1       # processes per node: trainer.devices under trainer=ddp, else 1
nodes: 1                # trainer.num_nodes under trainer=ddp
cpus_per_task: 8        # data loading workers + the main process (data.num_workers + 1 at least)
mem_gb: 32              # memory per node, GB
name: ${hydra.job.name} # SLURM job name
stderr_to_stdout: false
qos: null
comment: null
constraint: null        # e.g. a GPU type: hydra.launcher.constraint=a100
exclude: null
gres: null              # set instead of gpus_per_node where the cluster wants --gres=gpu:N
cpus_per_gpu: null
gpus_per_task: null
mem_per_gpu: null
mem_per_cpu: null
account: null
signal_delay_s: 120     # SIGUSR1 this long before the time limit
max_num_timeout: 0      # re-queues after a time-out; 0: runs do not resume from checkpoints
additional_parameters: {}  # other sbatch options, e.g. {mail-type: END}
array_parallelism: 256  # jobs of the sweep running at once
setup: null             # shell lines run before srun, e.g. ["module load cuda"]
