# @package model
# OOGNet's CPU profile: the same split of a ResNet-18, 128 px input, heads narrowed with the map
# and fewer proposals. Keys as in resnet101.yaml.
backbone: resnet18
profile:
  min_size: 128
  max_size: 192
  anchor_sizes: [16.0, 32.0, 64.0]
  box_reduced_channels: 64
  box_representation: 256
  grasp_hidden: [256, 256]
  rpn_post_nms_top_n: [300, 100]
  rois_per_image: 64
  detections_per_image: 100
  stream_stride: 8
