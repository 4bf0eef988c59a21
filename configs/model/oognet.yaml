# OOGNet (4.4, Fig. 4.5) and its training (4.6.2-4.6.3). num_classes and class names come from
# the dataset. Built by oognet.training.grasp.build_model with oognet.model.oognet.
# backbone and profile (the network's sizes) come from model/oognet_profile: resnet101 (4.4.1)
# or resnet18 (the CPU profile, same split of a smaller ResNet): model/oognet_profile=resnet18.
defaults:
  - oognet_profile: resnet101
  - _self_
name: OOGNet
pretrained: true       # 4.6.2: ImageNet weights; false = explicit random start (path ignored)
weights_path: ${paths.data_dir}/weights/resnet101-63fe2227.pth  # torchvision state dict
anchor_sizes: profile  # 4.4.1: 3 scales x 3 ratios. profile (model.profile.anchor_sizes) | fit | [a,b,c] px
angle_encoding: angle  # angle (thesis, 5 codes) | cos_sin (ablation, (cos 2θ, sin 2θ)) | bins
                       # (ablation: orientation bins + an offset each, as FCGN's anchors)
angle_bins: 6          # bins of the half turn for angle_encoding=bins (FCGN's k = 6)
box_head: mlp          # class/box head: mlp (reduced ROI + 2-layer MLP) | resnet (ablation: a
                       # copy of the grasp trunk per ROI); oognet.model.heads
grasp_output: per_class # 4.4.2: 5·k outputs, one grasp per class | agnostic (ablation: one
                       # grasp shared by all classes) | cells (ablation: a quality and a grasp
                       # per cell of the trunk's 7x7 map, the best cell's kept)
loss:                  # eq. 4.8: L_cls + λ[u>=1] L_box + λ'[u>=1] L_grasp
  box_weight: 1.0      # λ (thesis: 1)
  grasp_weight: 1.0    # λ' (thesis: 1); 0 trains a detector only (ablation)
  grasp_target: nearest # which rectangle of the object is g (thesis silent): nearest (to the ROI
                       # centre) | best (min of eq. 4.9 over the object's rectangles; ablation)
optimizer:             # 4.6.3: SGD; fields of oognet.optim.optimizer_and_schedule
  name: sgd            # sgd (thesis) | adamw (random-start CPU profile; momentum unused)
  lr: 1.0e-4
  momentum: 0.9
  weight_decay: 0.0    # not given in the thesis
  lr_step_iters: 10000 # lr divided by 10 every 10,000 iterations
  lr_gamma: 0.1
  warmup_iters: 0      # linear warm-up steps (ours; 0 = none, as in the thesis)
epochs:
  rpn: 10              # stage 1 (RPN only); its length is not given in the thesis (ours)
  end_to_end: 30       # stage 2; 4.6.3: at most 30 epochs
