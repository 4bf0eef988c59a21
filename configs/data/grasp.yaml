# The multi-object RGB-D grasp dataset (4.6.1) rendered by scripts/make_grasp_dataset.py, in
# the COCO-style format of oognet.data.format. Split 4:1 train/test by image, seeded (4.6.3).
name: grasp
root: ${paths.data_dir}/grasp_sim   # folder with annotations.json, rgb/, depth/
train_fraction: 0.8    # 4.6.3: 4:1
val_fraction: 0.1      # share of the training images kept for checkpoint selection (ours)
max_train_images: null # null: every training image; an int caps them (CPU runs)
batch_size: 16         # 4.6.3
num_workers: 0
augment:               # 4.6.2, fields of oognet.data.augment.AugmentConfig; null: none
  rotation_deg: 180.0
  translation_frac: 0.1
  background_prob: 0.5
  background_strength: [0.3, 0.8]
  hue_deg: 10.0
  saturation: [0.7, 1.3]
  illumination: [0.7, 1.3]
  rgb_noise_std: 5.0
  depth_noise_std_m: 0.002
