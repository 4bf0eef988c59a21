# Entry point of `python train.py`. Pick an experiment with `experiment=NAME`; any key can
# be overridden on the command line (`runs=3 data.subjects=[1,2]`), and `-m` sweeps.
defaults:
  - _self_
  - data: synthetic_mi
  - model: csp_cnn
  - trainer: cpu
  - logger: csv
  - paths: default
  - hydra: default
  - experiment: mi_csp_cnn

runner: eegnets.training.run_experiment  # what train.py calls with (cfg, output_dir)
experiment_name: ???  # set by the experiment file; names the output folder
seed: 0              # base seed; each (subject, run) fit uses seed + 1000*subject + run
runs: null           # runs per subject; null: one per held-out unit (session or fold; 1 under loso)
num_threads: 2       # torch intra-op threads (this project's CPU machines have 2 cores)
reference: null      # the thesis' values, shown beside ours (set by experiments)
