"""RoIAlign as two small matrix products per ROI: the same pooled features as torchvision's
``roi_align`` (``aligned=False``, a fixed sampling ratio), up to float rounding, in a fraction of
its CPU time.

RoIAlign (Mask R-CNN; the pooling of 4.4.2) averages, for each output bin ``(p, q)`` of a ROI,
``g x g`` bilinear samples of the map at ``(y_pi, x_qj)``. The sample rows depend only on ``p``
and the columns only on ``q``, a bilinear weight is a product of a row weight and a column
weight, and a sample counts only if both its row and its column lie in ``[-1, H]`` and
``[-1, W]``: so the pooled ROI is ``A_y F A_x^T`` per channel, with ``A_y`` ``(s, H)`` holding
each output row's averaged row weights and ``A_x`` ``(s, W)`` the columns'. Only the ROI's
window of the map has non-zero weights, so each ROI costs ``s w h C + s s h C`` multiply-adds
in two dense products, instead of torchvision's CPU kernel's ``4 g^2 s^2 C`` scattered reads on
one thread.

The map is read channels-last (``(H, W, C)``), the products run over the channels as the
contiguous dimension, and the result is a ``(R, C, s, s)`` tensor in channels_last memory
format, which is what the class/box head's 2 x 2 max pool reads fastest.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn


def axis_weights(start: Tensor, length: Tensor, size: int, bins: int, sampling: int) -> Tensor:
    """The averaged bilinear weights of one axis, ``(R, bins, size)``: row ``p`` of ROI ``r``
    weighs the map's ``size`` cells as the mean of the ``sampling`` samples of bin ``p`` do in
    torchvision's kernel (``aligned=False``: ``length`` at least 1 cell; samples outside
    ``[-1, size]`` count zero, inside they are clamped to ``[0, size - 1]``)."""
    length = length.clamp_min(1.0)
    bin_size = length / bins  # (R,)
    p = torch.arange(bins, dtype=start.dtype, device=start.device)
    i = torch.arange(sampling, dtype=start.dtype, device=start.device)
    # the kernel's order: start + p * bin + (i + 0.5) * bin / sampling
    pos = (start[:, None, None] + p[None, :, None] * bin_size[:, None, None]
           + (i[None, None, :] + 0.5) * bin_size[:, None, None] / sampling)  # (R, bins, g)
    valid = (pos >= -1.0) & (pos <= size)
    pos = pos.clamp_min(0.0)
    low = pos.floor().long()
    edge = low >= size - 1
    low = torch.where(edge, torch.full_like(low, size - 1), low)
    pos = torch.where(edge, low.to(pos.dtype), pos)
    high = torch.where(edge, low, low + 1)
    frac = pos - low.to(pos.dtype)
    scale = valid.to(pos.dtype) / sampling
    weights = torch.zeros(start.shape[0], bins, size, dtype=start.dtype, device=start.device)
    weights.scatter_add_(2, low, (1.0 - frac) * scale)
    weights.scatter_add_(2, high, frac * scale)
    return weights


def separable_roi_align(features: Tensor, boxes: list[Tensor], output_size: int,
                        spatial_scale: float, sampling_ratio: int) -> Tensor:
    """torchvision's ``roi_align(features, boxes, output_size, spatial_scale, sampling_ratio,
    aligned=False)`` for a positive ``sampling_ratio``, computed as ``A_y F A_x^T`` per ROI
    (see the module).

    Parameters
    ----------
    features : Tensor
        ``(N, C, H, W)`` float map, any memory format.
    boxes : list of Tensor
        Per image ``(R_i, 4)`` boxes ``(x1, y1, x2, y2)`` in image pixels.
    output_size : int
        ``s``: the pooled ROI is ``s x s``.
    spatial_scale : float
        Map cells per image pixel.
    sampling_ratio : int
        Samples per bin and axis (``g`` > 0).

    Returns
    -------
    Tensor
        ``(sum R_i, C, s, s)``, image by image, box by box, in channels_last memory format.
    """
    if sampling_ratio <= 0:
        raise ValueError(f"sampling_ratio must be positive (adaptive sampling is not "
                         f"separable into fixed weights), got {sampling_ratio}")
    if len(boxes) != features.shape[0]:
        raise ValueError(f"{len(boxes)} box lists for {features.shape[0]} feature maps")
    n_rois = sum(b.shape[0] for b in boxes)
    _, channels, height, width = features.shape
    out = torch.empty(n_rois, output_size, output_size, channels, dtype=features.dtype,
                      device=features.device)
    if n_rois == 0:
        return out.permute(0, 3, 1, 2)
    maps = features.permute(0, 2, 3, 1)  # (N, H, W, C) views; contiguous if channels_last
    if not maps[0].is_contiguous():
        maps = maps.contiguous()
    first = 0
    for image, image_boxes in enumerate(boxes):
        if image_boxes.shape[0] == 0:
            continue
        b = image_boxes.to(features.dtype) * spatial_scale
        wy = axis_weights(b[:, 1], b[:, 3] - b[:, 1], height, output_size, sampling_ratio)
        wx = axis_weights(b[:, 0], b[:, 2] - b[:, 0], width, output_size, sampling_ratio)
        rows, cols = _windows(wy), _windows(wx)
        fmap = maps[image]
        for k, ((y0, y1), (x0, x1)) in enumerate(zip(rows, cols, strict=True)):
            target = out[first + k]  # (s, s, C)
            if y1 <= y0 or x1 <= x0:
                target.zero_()  # every sample outside the map: zeros, as torchvision
                continue
            window = fmap[y0:y1, x0:x1]  # (h, w, C)
            if y1 - y0 <= x1 - x0:  # contract the longer axis first: fewer multiply-adds
                per_row = torch.matmul(wx[k, :, x0:x1], window)  # (h, s, C)
                torch.matmul(wy[k, :, y0:y1], per_row.reshape(y1 - y0, -1),
                             out=target.view(output_size, -1))
            else:
                per_col = torch.matmul(wy[k, :, y0:y1], window.reshape(y1 - y0, -1))
                # (s, w, C) -> per output row p: (s, w) @ (w, C)
                torch.matmul(wx[k, :, x0:x1], per_col.view(output_size, x1 - x0, -1),
                             out=target)
        first += image_boxes.shape[0]
    return out.permute(0, 3, 1, 2)


def _windows(weights: Tensor) -> list[tuple[int, int]]:
    """Per ROI the ``[first, last + 1)`` cells with a non-zero weight in ``(R, s, size)``;
    ``(0, 0)`` where there is none."""
    used = (weights != 0).any(dim=1)  # (R, size)
    size = used.shape[1]
    any_used = used.any(dim=1)
    first = torch.where(any_used, used.int().argmax(dim=1), 0)
    last = torch.where(any_used, size - used.flip(1).int().argmax(dim=1), 0)
    return list(zip(first.tolist(), last.tolist(), strict=True))


class SeparableRoIPool(nn.Module):
    """``pool`` (a single-map ``MultiScaleRoIAlign`` with a fixed sampling ratio, as OOGNet's
    :func:`oognet.model.heads.roi_pool`) computed on the CPU by :func:`separable_roi_align`:
    the same ``(R, C, s, s)`` features up to float rounding. The map's scale is inferred as
    ``MultiScaleRoIAlign`` does, a power of two of map size over the largest image size. On
    another device ``pool`` itself runs (its kernel there is parallel already).
    """

    def __init__(self, pool: nn.Module) -> None:
        super().__init__()
        names = list(pool.featmap_names)
        size = pool.output_size
        if len(names) != 1 or pool.sampling_ratio <= 0 or size[0] != size[1]:
            raise ValueError("SeparableRoIPool needs one feature map, a fixed sampling ratio "
                             f"and square output (got maps {names}, sampling_ratio "
                             f"{pool.sampling_ratio}, output_size {tuple(size)})")
        self.pool = pool
        self.featmap_name = names[0]
        self.output_size = int(size[0])
        self.sampling_ratio = int(pool.sampling_ratio)

    def forward(self, features: dict[str, Tensor], boxes: list[Tensor],
                image_shapes: list[tuple[int, int]]) -> Tensor:
        fmap = features[self.featmap_name]
        if fmap.device.type != "cpu":
            return self.pool(features, boxes, image_shapes)
        largest = max(s[0] for s in image_shapes)
        scale = 2.0 ** round(math.log2(fmap.shape[-2] / largest))
        return separable_roi_align(fmap, boxes, self.output_size, scale, self.sampling_ratio)
