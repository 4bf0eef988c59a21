run:
  dir: outputs/${experiment_name}/${now:%Y-%m-%d_%H-%M-%S}
sweep:
  dir: multirun/${experiment_name}/${now:%Y-%m-%d_%H-%M-%S}
  subdir: ${hydra.job.num}
job:
  chdir: false
