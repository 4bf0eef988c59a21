"""Post-processing of OOGNet's grasp outputs (thesis 4.4.2): the predicted class's grasp, the
best cell's grasp of the cell output, and grasp rectangles carried between the input image and
the resized network input.

Shapes: ``R`` detections, ``K`` object classes, ``D`` grasp code size, ``G`` grasps, ``S × S``
cells of the grasp trunk's map (7 × 7).
"""

from __future__ import annotations

import torch
from torch import Tensor


def select_class_grasps(grasp_regression: Tensor, labels: Tensor, code_size: int) -> Tensor:
    """The codes of each ROI's class from the class-specific output (4.4.2: "at inference the
    grasp of the predicted class is used"): ``(R, D·K)`` and labels ``(R,)`` in ``1..K`` ->
    ``(R, D)``. The grasp branch has no background output, so class u is column block u - 1.
    A class-agnostic output ``(R, D)`` (``grasp_output="agnostic"``, ablation) serves every class.
    """
    r, dk = grasp_regression.shape
    if dk % code_size:
        raise ValueError(f"grasp output width {dk} is not a multiple of code_size {code_size}")
    if dk == code_size:
        return grasp_regression
    if labels.numel() and (int(labels.min()) < 1 or int(labels.max()) > dk // code_size):
        raise ValueError(f"labels must be object classes 1..{dk // code_size}, got "
                         f"{labels.min().item()}..{labels.max().item()}")
    return grasp_regression.reshape(r, dk // code_size, code_size)[
        torch.arange(r, device=labels.device), labels - 1]


def cell_grasp_codes(maps: Tensor, position_std: Tensor) -> tuple[Tensor, Tensor]:
    """The cell output (``grasp_output="cells"``, :class:`oognet.model.heads.CellGraspHead`)
    ``(R, 1 + D, S, S)`` -> quality logits ``(R, S²)`` and normalised ROI-relative grasp codes
    ``(R, S², D)`` (those of :class:`oognet.model.targets.GraspCoder`); cell ``i·S + j`` is row
    ``i``, column ``j``.

    A cell predicts its grasp's centre relative to its own centre: the same 1×1 layers run at
    every cell and cannot know where they sit. The cell centre lies ``(j + ½)/S − ½`` ROI widths
    right of the ROI's centre (rows alike in heights), i.e. that offset over ``position_std``
    ``(2,)`` (the x, y codes' standard deviations) in normalised units, which is added here.
    """
    s = maps.shape[-1]
    flat = maps.flatten(2).transpose(1, 2)  # (R, S², 1 + D)
    u = (torch.arange(s, dtype=maps.dtype, device=maps.device) + 0.5) / s - 0.5
    offset = torch.stack([u.repeat(s) / position_std[0],
                          u.repeat_interleave(s) / position_std[1]], dim=1)  # (S², 2)
    return flat[:, :, 0], torch.cat([flat[:, :, 1:3] + offset, flat[:, :, 3:]], dim=2)


def best_cell_codes(quality: Tensor, codes: Tensor) -> Tensor:
    """The codes ``(R, D)`` of each ROI's highest-quality cell, from quality ``(R, S²)`` and
    codes ``(R, S², D)`` (:func:`cell_grasp_codes`): one grasp per object, as GR-ConvNet takes
    the best pixel of its quality map."""
    best = quality.argmax(dim=1)
    return codes[torch.arange(codes.shape[0], device=codes.device), best]


def resize_grasps(grasps: Tensor, original_size: tuple[int, int],
                  new_size: tuple[int, int]) -> Tensor:
    """Grasps ``(G, 5)`` from an image of ``original_size`` (h, w) to one of ``new_size``.

    Centres scale per axis. The opening vector ``w·(cos θ, sin θ)`` is scaled exactly, giving
    the new ``w`` and θ; ``h`` scales with the plate direction ``(-sin θ, cos θ)``. torchvision's
    resize keeps the aspect ratio, so the two factors differ only by rounding and the
    rectangle stays a rectangle.
    """
    rh = new_size[0] / original_size[0]
    rw = new_size[1] / original_size[1]
    x, y, w, h, t = grasps.unbind(1)
    c, s = torch.cos(t), torch.sin(t)
    new_w = w * torch.sqrt((rw * c) ** 2 + (rh * s) ** 2)
    new_h = h * torch.sqrt((rw * s) ** 2 + (rh * c) ** 2)
    new_t = torch.atan2(rh * s, rw * c)
    return torch.stack([x * rw, y * rh, new_w, new_h, new_t], dim=1)
