# Mask R-CNN for object detection and centroids (4.3.2, eq. 4.3), RGB only. num_classes and
# class names come from the dataset. Built by oognet.training.maskrcnn.build_model with
# oognet.detection.model.maskrcnn; the thesis does not say how it trained it: torchvision's
# recipe.
name: MaskRCNN
backbone: resnet50     # resnet50: torchvision's maskrcnn_resnet50_fpn layout | resnet18 (CPU)
pretrained: true       # false = explicit random start (weights_path is then ignored)
weights: coco          # coco: Mask R-CNN state dict (class layers start fresh) | imagenet: ResNet
weights_path: ${paths.data_dir}/weights/maskrcnn_resnet50_fpn_coco-bf2d0c1e.pth
init_from: null        # a maskrcnn.pt of this project to start from (fine-tuning on new frames;
                       # its class names and part sizes must be these; needs pretrained: false)
norm: null             # null: frozen_bn with pretrained weights, bn for a random start
trainable_layers: null # ResNet stages trained (0-5); null: 3 with pretrained weights, else 5
min_size: 480          # torchvision's resize; 480 / 640 keeps the Kinect's frames as they are
max_size: 640
detections_per_img: 100 # most objects returned per image (torchvision's default)
mask_threshold: 0.5    # mask probability above which a pixel is the object (masks, centroids)
fpn_channels: 256      # sizes of the parts, torchvision's defaults (oognet.detection.maskrcnn)
anchor_sizes: [32, 64, 128, 256, 512]  # px of the resized image, one per FPN level P2-P6
box_head_size: 1024    # width of the box head's two fully connected layers
mask_head_channels: 256
rpn_proposals_train: 2000  # RPN proposals kept per image, before and after its NMS
rpn_proposals_test: 1000
roi_samples: 512       # proposals sampled per image for the box and mask losses
optimizer:             # torchvision's reference: SGD, lr 0.02 for 16 images, scaled to batch 2
  name: sgd            # fields of oognet.optim.optimizer_and_schedule
  lr: 2.5e-3
  momentum: 0.9
  weight_decay: 1.0e-4
  lr_step_iters: 10000 # lr multiplied by lr_gamma every lr_step_iters steps
  lr_gamma: 0.1
  warmup_iters: 0      # a plain step decay
epochs: 10
