# @package model
# OOGNet's thesis architecture (4.4.1): two ResNet-101 streams, 224 px input -> a 28×28×1024
# merged map, anchors scaled from Faster R-CNN's 128-512 px at ~600 px. The sizes are keyword
# arguments of oognet.model.oognet (which reads this file for its defaults); select another
# profile with model/oognet_profile=resnet18, change one size with model.profile.KEY=VALUE.
backbone: resnet101
profile:
  min_size: 224                  # shorter image side at the network input (px)
  max_size: 320
  anchor_sizes: [32.0, 64.0, 128.0]  # px of the input; used when model.anchor_sizes=profile
  box_reduced_channels: 256      # class/box head: ROI channels before its MLP
  box_representation: 1024       # class/box head: MLP width
  grasp_hidden: [1024, 1024]     # grasp head: widths of its hidden FC layers
  rpn_post_nms_top_n: [2000, 300]  # proposals kept after NMS: training, testing (inference;
                                   # Faster R-CNN's 300, each costs the class/box head once)
  rois_per_image: 128            # ROIs sampled per image for the head losses
  detections_per_image: 100      # inference: detections kept after the class-wise NMS
                                 # (torchvision's 100); the grasp branch runs once on each
  stream_stride: 8               # stride of the merged map; 4 is an ablation (oognet.model.backbone)
