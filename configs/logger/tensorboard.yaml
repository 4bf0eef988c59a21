# needs `pip install -e '.[tensorboard]'`
_target_: lightning.pytorch.loggers.TensorBoardLogger
save_dir: ${paths.output_dir}/logs
