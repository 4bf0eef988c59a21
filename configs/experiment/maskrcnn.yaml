# @package _global_
# Mask R-CNN as the system uses it to find the objects and their centroids (4.3.2): ResNet-50
# FPN from torchvision's COCO weights (model.weights_path must exist, or model.pretrained=false),
# fine-tuned on the rendered dataset's instance masks (data.root), batch 2, tested on the 20 %
# split. Use trainer=gpu.
defaults:
  - override /data: grasp
  - override /model: maskrcnn
runner: oognet.training.maskrcnn.run_maskrcnn_experiment
experiment_name: maskrcnn
data:
  batch_size: 2
reference:   # thesis 4.7.4 (Table 4.8 text): "object detection using Mask RCNN (0.1s)"
  source: "4.7.4 Mask R-CNN detection time"
  detection_s: 0.1
