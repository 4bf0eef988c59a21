# needs `pip install -e '.[wandb]'`; offline unless an account is configured (WANDB_API_KEY,
# ~/.netrc or WANDB_MODE=online). Offline runs can be uploaded later with `wandb sync`.
_target_: lightning.pytorch.loggers.WandbLogger
project: bci-grasp
group: ${experiment_name}
save_dir: ${paths.output_dir}
offline: ${wandb_offline:}
