"""Mask R-CNN for object detection and centroids (thesis 4.3.2, Algorithm 3 line 28): the
model. Shapes: ``N`` images, ``R`` objects of an image, ``H`` x ``W`` the image, ``K`` object
classes.

4.3.2: "for each input RGB image, the network predicts the class, bounding box and segmentation
mask for every object"; the centroid of each object is the mean pixel position of its mask
(eq. 4.3, :func:`oognet.detection.instances.object_centroids`). The model is torchvision's Mask
R-CNN on a ResNet FPN backbone, RGB only:

* ``resnet50``: the layout of ``torchvision.models.detection.maskrcnn_resnet50_fpn`` (same
  modules and state-dict keys), so torchvision's COCO weights load into it; the class-specific
  layers (box classifier and regressor, mask logits) whose shape depends on ``K`` are dropped
  from the COCO file and start fresh.
* ``resnet18``: the same with a ResNet-18 FPN (``resnet_fpn_backbone``), for CPU runs.

The sizes of the parts are arguments whose defaults are torchvision's (so the ``resnet50``
layout stays that of the COCO file): FPN channels, anchor sizes, box-head width, mask-head
channels, RPN proposals kept and RoIs sampled per image. A CPU profile narrows them, since a
table scene has 3-5 objects of a few tens of pixels.

Weights come only from local files (``weights_path``): ``weights: coco`` (a Mask R-CNN state
dict) or ``weights: imagenet`` (a ResNet state dict for the backbone). ``pretrained=False`` is
the explicit random start; a missing file raises, there is no fallback.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

from torch import Tensor, nn
from torchvision.models.detection import MaskRCNN
from torchvision.models.detection.anchor_utils import AnchorGenerator
from torchvision.models.detection.backbone_utils import resnet_fpn_backbone
from torchvision.models.detection.faster_rcnn import FastRCNNPredictor, TwoMLPHead
from torchvision.models.detection.mask_rcnn import MaskRCNNHeads, MaskRCNNPredictor
from torchvision.ops import FrozenBatchNorm2d
from torchvision.ops.feature_pyramid_network import FeaturePyramidNetwork, LastLevelMaxPool

from oognet.model.backbone import local_weights_file
from oognet.model.export import load_torch_file

BACKBONES = ("resnet50", "resnet18")
WEIGHT_KINDS = ("coco", "imagenet")
NORM_LAYERS = {"frozen_bn": FrozenBatchNorm2d, "bn": nn.BatchNorm2d}
# torchvision's file names, for the error messages.
WEIGHT_FILES = {("resnet50", "coco"): "maskrcnn_resnet50_fpn_coco-bf2d0c1e.pth",
                ("resnet50", "imagenet"): "resnet50-0676ba61.pth",
                ("resnet18", "imagenet"): "resnet18-f37072fd.pth"}
# Layers whose shape depends on the number of classes: re-initialised when COCO weights load.
CLASS_SPECIFIC = ("roi_heads.box_predictor.", "roi_heads.mask_predictor.mask_fcn_logits.")
# torchvision's anchor sizes (px of the resized image), one per FPN level P2-P6.
DEFAULT_ANCHOR_SIZES = (32, 64, 128, 256, 512)
ASPECT_RATIOS = (0.5, 1.0, 2.0)
FPN_IN_CHANNELS = {"resnet18": [64, 128, 256, 512], "resnet50": [256, 512, 1024, 2048]}


def _weights_file(weights_path: str | os.PathLike[str] | None, backbone: str,
                  weights: str) -> dict[str, Tensor]:
    """The state dict in a local file; the errors say what to put where."""
    name = WEIGHT_FILES.get((backbone, weights))
    if name is None:
        raise ValueError(f"weights={weights!r} is not available for backbone={backbone!r}; "
                         f"available: {sorted(k for k in WEIGHT_FILES if k[0] == backbone)}")
    builder = ("maskrcnn_resnet50_fpn(weights='COCO_V1')" if weights == "coco"
               else f"{backbone}(weights='IMAGENET1K_V1')")
    path = local_weights_file(weights_path, "Mask R-CNN weights", (
        f"Save torchvision's state dict (e.g. {name}: torch.save(torchvision.models"
        f"{'.detection' if weights == 'coco' else ''}.{builder}.state_dict(), path) on a "
        f"machine with internet access) at a local path and pass it as weights_path, or "
        f"pass pretrained=False to start from random weights explicitly."))
    state = load_torch_file(path)
    if not isinstance(state, dict) or not all(isinstance(v, Tensor) for v in state.values()):
        raise ValueError(f"{path}: not a state dict (name -> tensor)")
    return state


def _load_coco(model: MaskRCNN, state: dict[str, Tensor]) -> list[str]:
    """Load a COCO Mask R-CNN state dict except the class-specific layers whose shape differs;
    returns the dropped keys. Any other mismatch raises: the file is not this architecture."""
    own = model.state_dict()
    unexpected = sorted(k for k in set(state) - set(own) if not k.endswith("num_batches_tracked"))
    dropped = sorted(k for k in set(state) & set(own) if state[k].shape != own[k].shape)
    wrong = [k for k in dropped if not k.startswith(CLASS_SPECIFIC)]
    missing = sorted(k for k in set(own) - set(state) if not k.endswith("num_batches_tracked"))
    if unexpected or wrong or missing:
        raise ValueError(f"not a torchvision Mask R-CNN ResNet-50 FPN state dict: unexpected "
                         f"{unexpected[:3]}, missing {missing[:3]}, other shapes {wrong[:3]}")
    model.load_state_dict({k: v for k, v in state.items() if k not in dropped}, strict=False)
    return dropped


def maskrcnn(num_classes: int, backbone: str = "resnet50", pretrained: bool = True,
             weights: str = "coco", weights_path: str | os.PathLike[str] | None = None,
             norm: str | None = None, trainable_layers: int | None = None,
             min_size: int = 480, max_size: int = 640, detections_per_img: int = 100,
             class_names: list[str] | None = None, fpn_channels: int = 256,
             anchor_sizes: Sequence[int] = DEFAULT_ANCHOR_SIZES, box_head_size: int = 1024,
             mask_head_channels: int = 256, rpn_proposals_train: int = 2000,
             rpn_proposals_test: int = 1000, roi_samples: int = 512) -> MaskRCNN:
    """Mask R-CNN for ``num_classes`` object classes (+ background), see the module docstring.

    Parameters
    ----------
    num_classes : int
        Object classes ``K``, background excluded.
    backbone : str
        ``"resnet50"`` (torchvision's ``maskrcnn_resnet50_fpn`` layout) or ``"resnet18"``.
    pretrained : bool
        ``False`` is the explicit random start (then ``weights_path`` must be ``None``).
    weights : str
        ``"coco"`` (a Mask R-CNN state dict; class-specific layers start fresh) or
        ``"imagenet"`` (a ResNet state dict for the backbone).
    weights_path : str or PathLike, optional
        The local weights file; needed with ``pretrained=True``.
    norm : str, optional
        ``"frozen_bn"`` (default with pretrained weights: their statistics are kept, as
        torchvision does) or ``"bn"`` (default for a random start).
    trainable_layers : int, optional
        ResNet stages trained, 0-5 (default 3 with pretrained weights, 5 without, as
        torchvision).
    min_size, max_size : int
        torchvision's resize (480 / 640: the Kinect's frames as they are).
    detections_per_img : int
        The most objects returned per image (torchvision's 100).
    class_names : list of str, optional
        Names of the labels ``1..K`` (needed by :class:`~oognet.detection.ObjectDetector`).
    fpn_channels : int
        Channels of every FPN level (torchvision's 256; another width starts the FPN fresh).
    anchor_sizes : sequence of int
        One anchor size (px of the resized image) per FPN level P2-P6, each with the aspect
        ratios 0.5, 1, 2.
    box_head_size : int
        Width of the box head's two fully connected layers.
    mask_head_channels : int
        Channels of the mask head's four 3x3 convolutions and its up-sampling.
    rpn_proposals_train, rpn_proposals_test : int
        Proposals the RPN keeps per image before and after its NMS, in training and testing.
    roi_samples : int
        Proposals per image sampled for the box and mask losses (a quarter positive).

    Returns
    -------
    MaskRCNN
        In training mode; ``model.config`` keeps the factory arguments (without the weights)
        so that :func:`oognet.detection.checkpoint.load_maskrcnn` can rebuild it.
    """
    if not isinstance(num_classes, int) or num_classes < 1:
        raise ValueError(f"num_classes must be a positive int, got {num_classes!r}")
    if backbone not in BACKBONES:
        raise ValueError(f"backbone must be one of {BACKBONES}, got {backbone!r}")
    if not isinstance(pretrained, bool):
        raise TypeError(f"pretrained must be a bool, got {type(pretrained).__name__}")
    if pretrained and weights not in WEIGHT_KINDS:
        raise ValueError(f"weights must be one of {WEIGHT_KINDS}, got {weights!r}")
    if not pretrained and weights_path is not None:
        raise ValueError(f"weights_path={str(weights_path)!r} given with pretrained=False; pass "
                         f"pretrained=True to load it or weights_path=None")
    if class_names is not None and len(class_names) != num_classes:
        raise ValueError(f"class_names has {len(class_names)} names for {num_classes} classes")
    anchor_sizes = tuple(int(a) for a in anchor_sizes)
    if len(anchor_sizes) != len(DEFAULT_ANCHOR_SIZES) or min(anchor_sizes) < 1:
        raise ValueError(f"anchor_sizes must be {len(DEFAULT_ANCHOR_SIZES)} positive sizes, one "
                         f"per FPN level P2-P6, got {anchor_sizes!r}")
    sizes = {"fpn_channels": fpn_channels, "box_head_size": box_head_size,
             "mask_head_channels": mask_head_channels, "rpn_proposals_train": rpn_proposals_train,
             "rpn_proposals_test": rpn_proposals_test, "roi_samples": roi_samples}
    bad = {k: v for k, v in sizes.items() if not isinstance(v, int) or v < 1}
    if bad:
        raise ValueError(f"sizes must be positive ints, got {bad}")
    norm = norm or ("frozen_bn" if pretrained else "bn")
    if norm not in NORM_LAYERS:
        raise ValueError(f"norm must be one of {tuple(NORM_LAYERS)}, got {norm!r}")
    trainable_layers = (3 if pretrained else 5) if trainable_layers is None else trainable_layers
    state = _weights_file(weights_path, backbone, weights) if pretrained else None
    fpn = resnet_fpn_backbone(backbone_name=backbone, weights=None, norm_layer=NORM_LAYERS[norm],
                              trainable_layers=trainable_layers)
    if state is not None and weights == "imagenet":
        try:
            fpn.body.load_state_dict({k: v for k, v in state.items() if not k.startswith("fc.")})
        except RuntimeError as err:
            raise ValueError(f"{weights_path}: not a torchvision {backbone} state dict: "
                             f"{err}") from err
    if fpn_channels != fpn.out_channels:
        fpn.fpn = FeaturePyramidNetwork(FPN_IN_CHANNELS[backbone], fpn_channels,
                                        extra_blocks=LastLevelMaxPool())
        fpn.out_channels = fpn_channels
    n_out = num_classes + 1
    model = MaskRCNN(
        fpn, num_classes=None, min_size=min_size, max_size=max_size,
        rpn_anchor_generator=AnchorGenerator(tuple((a,) for a in anchor_sizes),
                                             (ASPECT_RATIOS,) * len(anchor_sizes)),
        rpn_pre_nms_top_n_train=rpn_proposals_train, rpn_post_nms_top_n_train=rpn_proposals_train,
        rpn_pre_nms_top_n_test=rpn_proposals_test, rpn_post_nms_top_n_test=rpn_proposals_test,
        box_head=TwoMLPHead(fpn_channels * 7 * 7, box_head_size),
        box_predictor=FastRCNNPredictor(box_head_size, n_out),
        box_batch_size_per_image=roi_samples, box_detections_per_img=detections_per_img,
        mask_head=MaskRCNNHeads(fpn_channels, (mask_head_channels,) * 4, 1),
        mask_predictor=MaskRCNNPredictor(mask_head_channels, mask_head_channels, n_out))
    if state is not None and weights == "coco":
        try:
            _load_coco(model, state)
        except ValueError as err:
            raise ValueError(f"{weights_path}: {err}") from err
    model.config = {"num_classes": num_classes, "backbone": backbone, "norm": norm,
                    "trainable_layers": trainable_layers, "min_size": min_size,
                    "max_size": max_size, "detections_per_img": detections_per_img,
                    "class_names": None if class_names is None else list(class_names),
                    "anchor_sizes": list(anchor_sizes), **sizes}
    return model
