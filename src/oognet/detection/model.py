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

Weights come only from local files (``weights_path``): ``weights: coco`` (a Mask R-CNN state
dict) or ``weights: imagenet`` (a ResNet state dict for the backbone). ``pretrained=False`` is
the explicit random start; a missing file raises, there is no fallback.
"""

from __future__ import annotations

import os

from torch import Tensor, nn
from torchvision.models.detection import MaskRCNN
from torchvision.models.detection.backbone_utils import resnet_fpn_backbone
from torchvision.ops import FrozenBatchNorm2d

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
             class_names: list[str] | None = None) -> MaskRCNN:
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
    model = MaskRCNN(fpn, num_classes=num_classes + 1, min_size=min_size, max_size=max_size,
                     box_detections_per_img=detections_per_img)
    if state is not None and weights == "coco":
        try:
            _load_coco(model, state)
        except ValueError as err:
            raise ValueError(f"{weights_path}: {err}") from err
    model.config = {"num_classes": num_classes, "backbone": backbone, "norm": norm,
                    "trainable_layers": trainable_layers, "min_size": min_size,
                    "max_size": max_size, "detections_per_img": detections_per_img,
                    "class_names": None if class_names is None else list(class_names)}
    return model
