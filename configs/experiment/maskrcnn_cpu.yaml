# @package _global_
# Mask R-CNN that a 2-core CPU trains from a random start in an hour, good enough to find the
# generator's objects for the arm (4.3.2-4.3.3): a slim ResNet-18 FPN (128 channels, anchors
# 12-192 px matched to the 14-41 px objects of the resized image, 300 RPN proposals, 128 RoIs
# per image, box head 512, mask head 128), 240 x 320 input (boxes, masks and centroids come
# back at the camera's 480 x 640), AdamW 5e-4 with warm-up and one decay, batch 4, the 4.6.2
# augmentation, one torch thread, at most 6 epochs or an hour (trainer.max_time).
# Data: 1,000 rendered scenes, `python scripts/make_grasp_dataset.py --out data/grasp_sim_det
# --n-images 1000` (760 train, 40 validation, 200 held-out test images).
# Measured on this shared 2-core CPU: stopped by the hour's cap after 1,021 steps (5.4 epochs);
# held-out test box AP50 91.5 %, median mask-centroid error 1.3 px at 480 x 640 (89 % of the
# objects matched), 164 ms per image; details in docs/results/table_4_4.md.
# The full configuration (experiment=maskrcnn) is ResNet-50 FPN from COCO weights on a GPU.
defaults:
  - maskrcnn
  - _self_
experiment_name: maskrcnn_cpu
num_threads: 1
trainer:
  max_time: "00:01:00:00"  # the hour's cap (DD:HH:MM:SS): Lightning stops, validates, and the
                           # best validated epoch is tested; the steps reached depend on the load
data:
  root: ${paths.data_dir}/grasp_sim_det
  batch_size: 4
  val_fraction: 0.05
model:
  backbone: resnet18
  pretrained: false
  weights_path: null
  min_size: 240
  max_size: 320
  detections_per_img: 20   # a scene has 3-5 objects
  fpn_channels: 128
  anchor_sizes: [12, 24, 48, 96, 192]
  box_head_size: 512
  mask_head_channels: 128
  rpn_proposals_train: 300
  rpn_proposals_test: 150
  roi_samples: 128
  optimizer:
    name: adamw
    lr: 5.0e-4
    momentum: 0.0
    weight_decay: 1.0e-4
    warmup_iters: 100
    lr_step_iters: 850
    lr_gamma: 0.1
  epochs: 6
