_target_: lightning.pytorch.Trainer
accelerator: cpu
devices: 1
max_epochs: 40
fast_dev_run: false         # true: one batch of each loop, to check the wiring
deterministic: true
enable_progress_bar: false   # one bar over subject x run fits is shown instead
enable_model_summary: false
num_sanity_val_steps: 0
log_every_n_steps: 1
