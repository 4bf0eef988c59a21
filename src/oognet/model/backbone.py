"""OOGNet's two parallel ResNet feature extractors and the deep end of the same ResNet that the
grasp branch reuses (thesis 4.4.1-4.4.2, Fig. 4.5).

Shapes: ``N`` images; ``C`` channels of one stream (512 for ResNet-101, 128 for ResNet-18).

* Each stream is ``conv1`` through ``layer2`` of a torchvision ResNet (the thesis' "first 23
  layers"): ``(N, 3, H, W)`` -> ``(N, C, H/8, W/8)``. The RGB and the 3-channel depth maps are
  concatenated to ``(N, 2C, H/8, W/8)`` (1024 channels for ResNet-101, 28×28 at 224×224).
* The grasp trunk is the part of ``layer3`` that runs at its own width (``2C``) and stride, then
  ``layer4``. For ResNet-101 this is ``layer3[9:]`` (the last 14 bottlenecks) + ``layer4``, the
  "last 51 layers", 14×14×1024 -> 7×7×2048. ResNet-18 is split by the same rule: its
  ``layer3[0]`` is the strided 128 -> 256 block, so the trunk is ``layer3[1:]`` (one basic block
  taking 256 channels = the merged map, unchanged resolution) + ``layer4``, giving 7×7×512.
  No adapter layer is needed in either profile: the merged width equals ``layer3``'s width.
* ``stream_stride=4`` (ablation, not the thesis) drops the stride of the first ``layer2``
  block, so the streams end at stride 4: ``(N, C, H/4, W/4)``, 4x the cells of the thesis'
  map for the RPN and for ROI pooling (a 12 px object spans 3 cells instead of 1.5). Only
  strides change, no weight: ImageNet filters of ``layer2`` onwards then see features at twice
  their training resolution (torchvision's ``replace_stride_with_dilation`` would compensate,
  but it exists for bottleneck ResNets only, not for ResNet-18's basic blocks).
"""

from __future__ import annotations

import copy
import os
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import torch
import torchvision
from torch import Tensor, nn
from torchvision.models import ResNet
from torchvision.ops import FrozenBatchNorm2d

NormLayer = Callable[[int], nn.Module]


@dataclass(frozen=True)
class ResNetProfile:
    """How one torchvision ResNet is split into OOGNet's streams and grasp trunk."""

    stream_channels: int  # output of layer2
    trunk_start: int  # first block of layer3 in the grasp trunk
    trunk_channels: int  # output of layer4


PROFILES: dict[str, ResNetProfile] = {
    "resnet101": ResNetProfile(512, 9, 2048),
    "resnet18": ResNetProfile(128, 1, 512),
}

# torchvision's file names of its ImageNet (V1) ResNet state dicts: the ResNets that
# load_resnet builds (OOGNet's profiles and the Table 4.4 baselines' backbones).
RESNET_WEIGHT_FILES: dict[str, str] = {
    "resnet18": "resnet18-f37072fd.pth",
    "resnet34": "resnet34-b627a593.pth",
    "resnet50": "resnet50-0676ba61.pth",
    "resnet101": "resnet101-63fe2227.pth",
}


def _profile(name: str) -> ResNetProfile:
    if name not in PROFILES:
        raise ValueError(f"backbone must be one of {tuple(PROFILES)}, got {name!r}")
    return PROFILES[name]


def local_weights_file(weights_path: str | os.PathLike[str] | None, what: str,
                       hint: str) -> Path:
    """The existing local file ``weights_path`` of ``what`` (e.g. "ResNet weights"); nothing is
    ever downloaded. ``None`` or a missing file raises :class:`FileNotFoundError` ending in
    ``hint`` (what to put where, and the explicit ``pretrained=False`` way out)."""
    if weights_path is None:
        raise FileNotFoundError(f"pretrained=True but no weights_path given. {hint}")
    path = Path(weights_path)
    if not path.is_file():
        raise FileNotFoundError(f"{what} file not found: {path}. {hint}")
    return path


def load_resnet(name: str, weights_path: str | os.PathLike[str] | None, pretrained: bool,
                norm_layer: NormLayer | None = None) -> ResNet:
    """A torchvision ResNet (a key of :data:`RESNET_WEIGHT_FILES`), with ImageNet weights from
    a local state-dict file (4.6.2).

    Nothing is downloaded. ``pretrained=True`` needs ``weights_path``; a missing file raises,
    and a file that is not that ResNet's state dict raises ``ValueError`` naming it.
    ``pretrained=False`` is the only way to a random start, and then ``weights_path`` must be
    ``None``. ``norm_layer`` defaults to :class:`FrozenBatchNorm2d` with pretrained weights (the
    ImageNet statistics are kept, as torchvision's detection models do with small batches) and
    to :class:`nn.BatchNorm2d` for a random start, which has no statistics worth freezing.
    """
    if name not in RESNET_WEIGHT_FILES:
        raise ValueError(f"backbone must be one of {tuple(RESNET_WEIGHT_FILES)}, got {name!r}")
    if not isinstance(pretrained, bool):
        raise TypeError(f"pretrained must be a bool, got {type(pretrained).__name__}")
    if pretrained:
        path = local_weights_file(weights_path, "ResNet weights", (
            f"Put torchvision's ImageNet {name} state dict (e.g. {RESNET_WEIGHT_FILES[name]}, "
            f"saved on a machine with internet access with torch.save(torchvision.models."
            f"{name}(weights='IMAGENET1K_V1').state_dict(), path)) at a local path and pass it "
            f"as weights_path, or pass pretrained=False to start from random weights "
            f"explicitly."))
    elif weights_path is not None:
        raise ValueError(f"weights_path={str(weights_path)!r} given with pretrained=False; "
                         f"pass pretrained=True to load it or weights_path=None")
    norm = norm_layer or (FrozenBatchNorm2d if pretrained else nn.BatchNorm2d)
    net = getattr(torchvision.models, name)(weights=None, norm_layer=norm)
    if pretrained:
        try:
            net.load_state_dict(torch.load(path, map_location="cpu", weights_only=True))
        except RuntimeError as err:  # missing, unexpected or misshapen keys
            raise ValueError(f"{path} is not a torchvision {name} state dict: {err}") from err
    return net


STREAM_STRIDES = (8, 4)  # 8: the thesis' conv1..layer2 (4.4.1); 4: ablation, see module


def resnet_stream(net: ResNet, stride: int = 8) -> nn.Sequential:
    """``conv1`` .. ``layer2`` of ``net``: ``(N, 3, H, W)`` -> ``(N, C, H/stride, W/stride)``.

    ``stride=4`` sets the stride-2 convolutions of ``layer2[0]`` (its main path and its
    downsampling shortcut) to stride 1; ``net`` is changed in place."""
    if stride not in STREAM_STRIDES:
        raise ValueError(f"stream_stride must be one of {STREAM_STRIDES}, got {stride!r}")
    if stride == 4:
        for conv in net.layer2[0].modules():
            if isinstance(conv, nn.Conv2d) and conv.stride == (2, 2):
                conv.stride = (1, 1)
    return nn.Sequential(net.conv1, net.bn1, net.relu, net.maxpool, net.layer1, net.layer2)


def grasp_trunk(net: ResNet, trunk_start: int) -> nn.Sequential:
    """``layer3[trunk_start:]`` + ``layer4`` of ``net`` (4.4.2): ``(R, 2C, 14, 14)`` ->
    ``(R, trunk_channels, 7, 7)``."""
    return nn.Sequential(*net.layer3[trunk_start:], net.layer4)


class TwoStreamBackbone(nn.Module):
    """Two parallel streams on RGB and 3-channel depth, merged by concatenation (4.4.1).

    Input ``(N, 6, H, W)``: RGB in channels 0-2, depth in 3-5. Output ``{"0": (N, 2C, H/s,
    W/s)}`` (``s`` = 8, or 4 with ``stream_stride=4``), the single feature map torchvision's RPN
    and ROI pooling expect; both read the stride from the map's size.
    """

    def __init__(self, rgb_stream: nn.Module, depth_stream: nn.Module, out_channels: int) -> None:
        super().__init__()
        if rgb_stream is depth_stream:
            raise ValueError("rgb_stream and depth_stream must be separate modules (4.4.1: two "
                             "parallel extractors with their own weights)")
        self.rgb_stream = rgb_stream
        self.depth_stream = depth_stream
        self.out_channels = out_channels

    def forward(self, images: Tensor) -> dict[str, Tensor]:
        if images.ndim != 4 or images.shape[1] != 6:
            raise ValueError(f"expected (N, 6, H, W) RGB + depth images, got {list(images.shape)}")
        merged = torch.cat([self.rgb_stream(images[:, :3]), self.depth_stream(images[:, 3:])], 1)
        return OrderedDict([("0", merged)])


def build_backbone(name: str = "resnet101", weights_path: str | os.PathLike[str] | None = None,
                   pretrained: bool = True, norm_layer: NormLayer | None = None,
                   stream_stride: int = 8) -> tuple[TwoStreamBackbone, nn.Sequential, int]:
    """The two streams and the grasp trunk, all three from the same (ImageNet) ResNet (4.6.2).
    ``stream_stride``: 8 (thesis) or 4 (ablation, see module); the trunk is the same for both.

    Returns ``(backbone, grasp_trunk, trunk_channels)``.
    """
    profile = _profile(name)
    net = load_resnet(name, weights_path, pretrained, norm_layer)
    stream = resnet_stream(net, stream_stride)
    backbone = TwoStreamBackbone(stream, copy.deepcopy(stream), 2 * profile.stream_channels)
    return backbone, grasp_trunk(net, profile.trunk_start), profile.trunk_channels
