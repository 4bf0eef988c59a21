"""OOGNet's joint ROI loss (thesis 4.4.3, eqs. 4.8-4.11) as free functions over tensors.

Shapes: ``R`` sampled ROIs of the batch, ``F`` ROIs that went through the grasp branch, ``K``
object classes (labels ``0..K``, 0 = background), ``D`` grasp code size (5 or 6).

All regression inputs are in normalised units (zero mean, unit variance, 4.4.3). Per ROI the
loss is eq. 4.8; the returned terms are each summed over ROIs and divided by ``R``, so their
sum is the mean of L_total over the sampled ROIs, as in Fast R-CNN.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

from oognet.model.postprocess import select_class_grasps


def smooth_l1(x: Tensor) -> Tensor:
    """Element-wise smooth L1 with the switch at |x| = 1 (eq. 4.10)."""
    ax = x.abs()
    return torch.where(ax <= 1, 0.5 * x * x, ax - 0.5)


def periodic_difference(d: Tensor, period: float) -> Tensor:
    """``d`` modulo ``period``, mapped to ``[-period/2, period/2)``."""
    return torch.remainder(d + period / 2, period) - period / 2


def box_loss(pred: Tensor, target: Tensor) -> Tensor:
    """L_box per ROI: smooth L1 summed over the 4 box codes, ``(R, 4)`` -> ``(R,)``."""
    return smooth_l1(pred - target).sum(dim=1)


def grasp_loss(pred: Tensor, target: Tensor, angle_period: float | None = None) -> Tensor:
    """L_grasp per ROI (eq. 4.9), ``(F, D)`` -> ``(F,)``.

    With ``angle_period`` (the period π of θ expressed in normalised units, i.e. π / std_θ) the
    difference of the angle code (column 4) is taken modulo that period, so a prediction θ + π
    for a target θ costs nothing. ``None`` for the continuous ``(cos 2θ, sin 2θ)`` code.
    """
    d = pred - target
    if angle_period is not None:
        d = torch.cat([d[:, :4], periodic_difference(d[:, 4:5], angle_period), d[:, 5:]], dim=1)
    return smooth_l1(d).sum(dim=1)


def oognet_roi_loss(class_logits: Tensor, box_regression: Tensor, grasp_regression: Tensor,
                    labels: Tensor, box_targets: Tensor, grasp_targets: Tensor,
                    grasp_rois: Tensor, angle_period: float | None = None,
                    box_weight: float = 1.0, grasp_weight: float = 1.0) -> dict[str, Tensor]:
    """eq. 4.8: L_cls + λ[u ≥ 1] L_box + λ'[u ≥ 1] L_grasp, averaged over the R ROIs.

    ``class_logits`` ``(R, K+1)``; ``box_regression`` ``(R, 4(K+1))`` class-specific codes;
    ``grasp_regression`` ``(F, D·K)`` class-specific codes (or ``(F, D)`` class-agnostic ones)
    of the ROIs ``grasp_rois`` ``(F,)`` (indices into the R ROIs; the grasp branch has no
    background output); ``labels`` ``(R,)`` the ground-truth class u; ``box_targets``
    ``(R, 4)``; ``grasp_targets`` ``(F, D)``.
    ``box_weight`` and ``grasp_weight`` are λ and λ' (1 in the thesis).

    Returns ``loss_classifier``, ``loss_box_reg`` and ``loss_grasp`` (scalars).
    """
    n = labels.shape[0]
    if n == 0:
        raise ValueError("oognet_roi_loss needs at least one ROI")
    loss_cls = F.cross_entropy(class_logits, labels)  # L_cls = -log p_u, mean over ROIs
    fg = labels >= 1  # eq. 4.11
    fg_idx = torch.nonzero(fg).squeeze(1)
    box = box_regression.reshape(n, -1, 4)[fg_idx, labels[fg_idx]]  # t_u
    loss_box = box_loss(box, box_targets[fg_idx]).sum() / n
    g_labels = labels[grasp_rois]
    g_fg = torch.nonzero(g_labels >= 1).squeeze(1)  # eq. 4.11 for the grasp term
    pred = select_class_grasps(grasp_regression[g_fg], g_labels[g_fg], grasp_targets.shape[1])
    loss_grasp = grasp_loss(pred, grasp_targets[g_fg], angle_period).sum() / n  # G_u, eq. 4.9
    return {"loss_classifier": loss_cls, "loss_box_reg": box_weight * loss_box,
            "loss_grasp": grasp_weight * loss_grasp}
