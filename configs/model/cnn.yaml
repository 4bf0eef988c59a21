# The CNN of Fig. 4.2 on the filtered channels, no projection: the "CNN" ablation row of
# Table 4.1. Also the base of csp_cnn and pca_cnn, which only swap the projection.
name: CNN
projection:
  _target_: eegnets.projections.IdentityProjection
net:                  # keyword arguments of eegnets.models.EEGCNN (stored in checkpoints)
  n_filters: [8, 16, 32]
  kernel_time: [11, 7, 5]
  pool_time: [8, 4, 4]
  kernel_chans: 1
  hidden: [64]
  dropout: 0.5
optimizer:            # fields of bcirun.optim.make_optimizer
  name: adamw
  lr: 3.0e-3
  weight_decay: 1.0e-2
# small-data options (eegnets.small_data); the defaults are the plain thesis recipe
align: null           # euclidean / riemann: whiten each session by its (Euclidean / Riemannian) mean covariance before the projection
ensemble: 1           # K > 1: average the class probabilities of K seeds' decoders
crop_s: null          # L s: train on sliding crops of L s, test on the mean over a trial's crops
n_crops: 5            # crops per epoch, evenly spaced (used only with crop_s)
pretrain: null        # other_subjects: pre-train projection + CNN on the other subjects, fine-tune on each fold
pretrain_epochs: 20   # epochs of that pre-training (best validation loss on the other subjects kept)
tune_weight_decay: null        # [a, b, ...]: per fold, one fit per weight decay, the lowest validation loss kept
early_stopping_patience: null  # N: stop a fit after N epochs without a lower validation loss
