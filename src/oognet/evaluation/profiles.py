"""The rows of Table 4.4 (thesis 4.7.3) with the thesis' values, and the run profiles: the
sizes of one run of the table (networks, input size, images); the training budget itself
comes from OOGNet's config."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any


@dataclass(frozen=True)
class TableRow:
    """One row of Table 4.4 and the thesis' (mAPg %, fps) for it."""

    key: str
    name: str
    kind: str  # "grconvnet" | "fcgn" | "oognet"
    modality: str
    thesis_mapg: float
    thesis_fps: float
    fcgn_backbone: str | None = None  # the thesis' FCGN backbone


ROWS = (
    TableRow("grconvnet_rgbd", "Faster-RCNN (RGB) + GR-ConvNet (RGB-D)", "grconvnet", "rgbd",
             72.1, 46.9),
    TableRow("fcgn50_rgb", "Faster-RCNN (RGB) + (ResNet-50) FCGN (RGB)", "fcgn", "rgb",
             64.5, 11.9, "resnet50"),
    TableRow("fcgn50_rgd", "Faster-RCNN (RGB) + (ResNet-50) FCGN (RGD)", "fcgn", "rgd",
             63.3, 11.9, "resnet50"),
    TableRow("fcgn101_rgb", "Faster-RCNN (RGB) + (ResNet-101) FCGN (RGB)", "fcgn", "rgb",
             69.5, 10.2, "resnet101"),
    TableRow("fcgn101_rgd", "Faster-RCNN (RGB) + (ResNet-101) FCGN (RGD)", "fcgn", "rgd",
             68.2, 10.2, "resnet101"),
    TableRow("oognet", "OOGNet (RGB-D)", "oognet", "rgbd", 80.4, 11.1),
)


@dataclass(frozen=True)
class Profile:
    """Sizes of one run of the table; the training budget itself comes from OOGNet's config."""

    oognet_experiment: str
    oognet_overrides: tuple[str, ...]
    input_size: int  # px, square input of the dense grasp models
    detector_backbone: str
    grasp_lr: float  # Adam, GR-ConvNet and FCGN
    grconvnet_channels: int  # base width c (paper: 32)
    fcgn_backbones: dict[str, str]  # thesis backbone -> the one run
    pretrained: bool  # ImageNet weights for every ResNet
    n_images: int  # images rendered when no dataset is given
    fps_images: int  # images timed, one at a time
    fps_warmup: int  # untimed images before them
    figure_scenes: int
    detector_overrides: dict[str, Any] = field(default_factory=dict)


PROFILES = {
    # oognet_cpu's recipe on a smaller budget (128 images x 8 epochs), so that all six models
    # train in about half an hour on 2 free cores.
    "cpu": Profile("oognet_cpu", ("data.max_train_images=128", "model.epochs.rpn=1",
                                  "model.epochs.end_to_end=7"), 128, "resnet18", 1e-3, 16,
                   {"resnet50": "resnet18", "resnet101": "resnet18"}, False, 200, 20, 3, 3),
    "full": Profile("oognet", (), 224, "resnet50", 1e-3, 32,
                    {"resnet50": "resnet50", "resnet101": "resnet101"}, True, 784, 100, 10, 4),
    "tiny": Profile("oognet_cpu", ("++model.profile.min_size=64", "++model.profile.max_size=96",
                                   "++model.profile.rois_per_image=32", "data.batch_size=2",
                                   "data.max_train_images=2", "data.val_fraction=0.25",
                                   "data.num_workers=0", "model.epochs.rpn=1",
                                   "model.epochs.end_to_end=1"),
                    64, "resnet18", 1e-3, 4,
                    {"resnet50": "resnet18", "resnet101": "resnet18"}, False, 6, 1, 1, 1,
                    {"min_size": 64, "max_size": 96}),
}


def with_input_size(profile: Profile, size: int | None) -> Profile:
    """``profile`` with every model's input at ``size`` px on the shorter side: OOGNet's and
    Faster R-CNN's ``min_size`` (``max_size`` 1.5x, which a 4:3 image never reaches) and the
    dense grasp models' square input. ``None`` keeps the profile."""
    if size is None:
        return profile
    if size < 32:
        raise ValueError(f"--input-size must be at least 32 px, got {size}")
    sizes = {"min_size": size, "max_size": math.ceil(1.5 * size)}
    return replace(profile, input_size=size,
                   oognet_overrides=(*profile.oognet_overrides,
                                     *(f"++model.profile.{k}={v}" for k, v in sizes.items())),
                   detector_overrides={**profile.detector_overrides, **sizes})


def model_key(row: TableRow, profile: Profile) -> str:
    """The trained model a row uses (rows of one FCGN backbone and modality share one)."""
    if row.kind == "fcgn":
        return f"fcgn_{profile.fcgn_backbones[row.fcgn_backbone]}_{row.modality}"
    return row.kind
