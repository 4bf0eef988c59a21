"""OOGNet's joint ROI loss (thesis 4.4.3, eqs. 4.8-4.11) as free functions over tensors.

Shapes: ``R`` sampled ROIs of the batch, ``F`` ROIs that went through the grasp branch, ``K``
object classes (labels ``0..K``, 0 = background), ``D`` grasp code size (5, 6 or 4 + 2B), ``S²``
cells of the cell output's grid, ``P`` positive cells.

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


GRASP_LOSS_PARTS = ("x", "y", "w", "h", "angle")  # the columns of grasp_loss_parts


def grasp_loss_parts(pred: Tensor, target: Tensor, angle_period: float | None = None,
                     angle_bins: int = 0) -> Tensor:
    """L_grasp per ROI (eq. 4.9) split by grasp parameter, ``(F, D)`` -> ``(F, 5)``: the smooth
    L1 terms of the ``x``, ``y``, ``w`` and ``h`` codes and the angle term
    (:data:`GRASP_LOSS_PARTS`); a row sums to :func:`grasp_loss`.

    With ``angle_period`` (the period π of θ expressed in normalised units, i.e. π / std_θ) the
    difference of the angle code (column 4) is taken modulo that period, so a prediction θ + π
    for a target θ costs nothing. ``None`` for the continuous ``(cos 2θ, sin 2θ)`` code, whose
    angle term is the sum of its two columns' terms.
    ``angle_bins`` ``B`` > 0 selects the ``"bins"`` code (:class:`oognet.model.targets.GraspCoder`):
    its angle term is the cross-entropy of the ``B`` bin scores against the target's bin plus
    smooth L1 on that bin's offset.
    """
    position = smooth_l1(pred[:, :4] - target[:, :4])
    if angle_bins:
        angle = _binned_angle_loss(pred, target, angle_bins)
    else:
        d = pred[:, 4:] - target[:, 4:]
        if angle_period is not None:
            d = periodic_difference(d, angle_period)
        angle = smooth_l1(d).sum(dim=1)
    return torch.cat([position, angle[:, None]], dim=1)


def grasp_loss(pred: Tensor, target: Tensor, angle_period: float | None = None,
               angle_bins: int = 0) -> Tensor:
    """L_grasp per ROI (eq. 4.9), ``(F, D)`` -> ``(F,)``: the sum of :func:`grasp_loss_parts`
    (arguments as there)."""
    return grasp_loss_parts(pred, target, angle_period, angle_bins).sum(dim=1)


def _binned_angle_loss(pred: Tensor, target: Tensor, b: int) -> Tensor:
    """The angle term of the bins code, ``(F,)``: columns 4..4+B offsets, 4+B.. scores."""
    if pred.shape[1] != 4 + 2 * b or target.shape[1] != 4 + 2 * b:
        raise ValueError(f"the bins code of {b} bins has {4 + 2 * b} columns, got "
                         f"{pred.shape[1]} (prediction) and {target.shape[1]} (target)")
    target_bin = target[:, 4 + b:].argmax(dim=1, keepdim=True)
    bin_score = F.cross_entropy(pred[:, 4 + b:], target_bin[:, 0], reduction="none")
    offset = smooth_l1(pred[:, 4:4 + b].gather(1, target_bin)
                       - target[:, 4:4 + b].gather(1, target_bin))[:, 0]
    return bin_score + offset


def detection_roi_loss(class_logits: Tensor, box_regression: Tensor, labels: Tensor,
                       box_targets: Tensor, box_weight: float = 1.0) -> dict[str, Tensor]:
    """The first two terms of eq. 4.8, L_cls + λ[u ≥ 1] L_box, averaged over the R ROIs; inputs
    as in :func:`oognet_roi_loss`. Returns ``loss_classifier`` and ``loss_box_reg``."""
    n = labels.shape[0]
    if n == 0:
        raise ValueError("the ROI loss needs at least one ROI")
    loss_cls = F.cross_entropy(class_logits, labels)  # L_cls = -log p_u, mean over ROIs
    fg_idx = torch.nonzero(labels >= 1).squeeze(1)  # eq. 4.11
    box = box_regression.reshape(n, -1, 4)[fg_idx, labels[fg_idx]]  # t_u
    loss_box = box_loss(box, box_targets[fg_idx]).sum() / n
    return {"loss_classifier": loss_cls, "loss_box_reg": box_weight * loss_box}


def oognet_roi_loss(class_logits: Tensor, box_regression: Tensor, grasp_regression: Tensor,
                    labels: Tensor, box_targets: Tensor, grasp_targets: Tensor,
                    grasp_rois: Tensor, angle_period: float | None = None,
                    box_weight: float = 1.0, grasp_weight: float = 1.0,
                    angle_bins: int = 0) -> dict[str, Tensor]:
    """eq. 4.8: L_cls + λ[u ≥ 1] L_box + λ'[u ≥ 1] L_grasp, averaged over the R ROIs.

    ``class_logits`` ``(R, K+1)``; ``box_regression`` ``(R, 4(K+1))`` class-specific codes;
    ``grasp_regression`` ``(F, D·K)`` class-specific codes (or ``(F, D)`` class-agnostic ones)
    of the ROIs ``grasp_rois`` ``(F,)`` (indices into the R ROIs; the grasp branch has no
    background output); ``labels`` ``(R,)`` the ground-truth class u; ``box_targets``
    ``(R, 4)``; ``grasp_targets`` ``(F, D)``.
    ``box_weight`` and ``grasp_weight`` are λ and λ' (1 in the thesis); ``angle_period`` and
    ``angle_bins`` as in :func:`grasp_loss`.

    Returns ``loss_classifier``, ``loss_box_reg`` and ``loss_grasp`` (scalars).
    """
    losses = detection_roi_loss(class_logits, box_regression, labels, box_targets, box_weight)
    g_labels = labels[grasp_rois]
    g_fg = torch.nonzero(g_labels >= 1).squeeze(1)  # eq. 4.11 for the grasp term
    pred = select_class_grasps(grasp_regression[g_fg], g_labels[g_fg], grasp_targets.shape[1])
    loss_grasp = grasp_loss(pred, grasp_targets[g_fg], angle_period,
                            angle_bins).sum() / labels.shape[0]  # G_u, eq. 4.9
    return {**losses, "loss_grasp": grasp_weight * loss_grasp}


def cell_grasp_loss(quality: Tensor, codes: Tensor, targets: Tensor, positive: Tensor,
                    angle_period: float | None = None, angle_bins: int = 0) -> Tensor:
    """L_grasp per ROI of the cell output (``grasp_output="cells"``, an ablation), ``(F,)``.

    ``quality`` ``(F, S²)`` logits and ``codes`` ``(F, S², D)`` normalised ROI-relative codes
    (:func:`oognet.model.postprocess.cell_grasp_codes`); ``positive`` ``(F, S²)`` marks the
    cells that hold one of the object's rectangles (at least one per ROI) and ``targets``
    ``(P, D)`` their codes, in the order of ``codes[positive]``. The term is eq. 4.9 on each
    positive cell's code, averaged over the ROI's positive cells, plus the binary cross-entropy
    of the qualities (1 on positive cells, 0 elsewhere), averaged over the positive and over the
    negative cells separately: a ROI has a few positives among S² cells, and equal weight keeps
    them from being drowned. ``angle_period`` and ``angle_bins`` as in :func:`grasp_loss`.
    """
    pos = positive.to(quality.dtype)
    n_pos = pos.sum(dim=1)
    if not bool((n_pos > 0).all()):
        raise ValueError("cell_grasp_loss needs at least one positive cell per ROI")
    rows = torch.nonzero(positive)[:, 0]
    regression = quality.new_zeros(quality.shape[0]).index_add(
        0, rows, grasp_loss(codes[positive], targets, angle_period, angle_bins)) / n_pos
    bce = F.binary_cross_entropy_with_logits(quality, pos, reduction="none")
    n_neg = (1 - pos).sum(dim=1).clamp(min=1)
    return regression + (bce * pos).sum(dim=1) / n_pos + (bce * (1 - pos)).sum(dim=1) / n_neg
