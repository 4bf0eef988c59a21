"""Regression targets of OOGNet's ROI branches (thesis 4.4.3): grasp coding, the choice of one
grasp per proposal, and the zero-mean / unit-variance statistics of the targets.

Shapes: ``R`` ROIs, ``G`` grasp rectangles of an image, ``D`` grasp code size (5 for the
``"angle"`` encoding, 6 for ``"cos_sin"``, ``4 + 2B`` for ``"bins"`` with ``B`` bins).

A grasp is ``(x, y, w, h, θ)`` in pixels and radians (eq. 4.7, Fig. 4.4): centre, gripper
opening ``w`` along ``(cos θ, sin θ)``, plate height ``h`` across it. It is coded relative to an
ROI ``(x1, y1, x2, y2)`` with centre ``(cx, cy)``, size ``(pw, ph)`` and scale ``s = sqrt(pw·ph)``::

    tx = (x - cx) / pw      ty = (y - cy) / ph      tw = log(w / s)      th = log(h / s)

``w`` and ``h`` use the rotation-invariant scale ``s`` because they are not aligned with the
ROI's axes. The angle is periodic: θ and θ + π are the same rectangle. Three encodings handle it:

* ``"angle"`` (the thesis' 5 parameters): the target is θ wrapped to ``[-π/2, π/2)`` and the
  grasp loss takes the difference between prediction and target modulo π (see
  :func:`oognet.model.loss.grasp_loss`), so θ and θ + π cost nothing and there is no jump at
  ±π/2.
* ``"cos_sin"`` (ablation, as GR-ConvNet): the target is ``(cos 2θ, sin 2θ)``, continuous and
  invariant under θ -> θ + π by construction; decoded with ``θ = atan2(sin, cos) / 2``.
* ``"bins"`` (ablation, as FCGN's oriented anchors, Zhou et al. 2018): the half turn is cut into
  ``B`` bins of width ``π / B`` centred at :func:`angle_bin_centres`; the code is ``B`` offsets
  ``wrap(θ − c_b) / (π / B)`` (one per bin) and ``B`` bin scores. The target's scores are the
  one-hot vector of the bin nearest θ modulo π; the loss is a cross-entropy over the bins plus
  smooth L1 on the target bin's offset only, and decoding takes the best-scored bin and its
  offset. Where an object's rectangles point two ways, the scores can hold both, and decoding
  picks one, instead of regressing to an angle between them.

An object has several grasp rectangles and a ROI regresses one. 4.4.3 does not say which one is
the target ``g``; two rules are offered (``grasp_target``):

* ``"nearest"`` (default): the rectangle whose centre is nearest the ROI's centre
  (:func:`nearest_grasps`), a fixed target per ROI.
* ``"best"`` (ablation): the rectangle the current prediction is nearest to in the grasp loss,
  i.e. L_grasp = min over the object's rectangles g of eq. 4.9 (:func:`best_grasp_codes`). A
  prediction counts as correct when it matches any of the object's rectangles (4.7.3), and this
  loss asks for exactly that, instead of one rectangle chosen by geometry.

The cell output (``grasp_output="cells"``, ablation) has no single target: each cell of the
grasp trunk's 7 × 7 map regresses the object's rectangle whose centre falls in it
(:func:`cell_grasp_targets`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import Tensor
from torchvision.models.detection._utils import BoxCoder
from torchvision.ops import box_iou

from oognet.model.loss import grasp_loss

ANGLE_ENCODINGS = ("angle", "cos_sin", "bins")
DEFAULT_ANGLE_BINS = 6  # as FCGN's k = 6 oriented anchors (Zhou et al. 2018): 30° bins
GRASP_TARGETS = ("nearest", "best")
# |t_w|, |t_h| decoded at most (torchvision BoxCoder's bound, here on both sides): the decoded
# w and h stay finite and > 0 whatever a network outputs (an evaluator rejects w or h <= 0).
LOG_SIZE_CLIP = math.log(1000.0 / 16)


def wrap_angle(theta_rad: Tensor) -> Tensor:
    """Angles mapped to ``[-π/2, π/2)``: a grasp rectangle is symmetric under a half turn."""
    return torch.remainder(theta_rad + math.pi / 2, math.pi) - math.pi / 2


def angle_bin_centres(k: int) -> Tensor:
    """The ``k`` angles ``−π/2 + (b + ½) π / k`` in radians, evenly over a half turn, ``(k,)``:
    the centres of the ``"bins"`` angle code and FCGN's anchor angles."""
    return -math.pi / 2 + (torch.arange(k, dtype=torch.float32) + 0.5) * math.pi / k


class GraspCoder:
    """Encode grasps ``(R, 5)`` relative to ROIs ``(R, 4)`` into codes ``(R, D)`` and back.

    ``angle_bins`` is ``B`` of the ``"bins"`` encoding (ignored by the other two).
    """

    def __init__(self, angle_encoding: str = "angle",
                 angle_bins: int = DEFAULT_ANGLE_BINS) -> None:
        if angle_encoding not in ANGLE_ENCODINGS:
            raise ValueError(f"angle_encoding must be one of {ANGLE_ENCODINGS}, "
                             f"got {angle_encoding!r}")
        if angle_encoding == "bins" and (not isinstance(angle_bins, int) or angle_bins < 2):
            raise ValueError(f"angle_bins must be an int >= 2, got {angle_bins!r}")
        self.angle_encoding = angle_encoding
        # B of the bins code, 0 for the others (the loss reads it: see grasp_loss).
        self.angle_bins = angle_bins if angle_encoding == "bins" else 0
        self.code_size = {"angle": 5, "cos_sin": 6, "bins": 4 + 2 * self.angle_bins}[
            angle_encoding]
        # Leading codes normalised to zero mean / unit variance (4.4.3); the bins code's
        # offsets (already in bin widths) and scores are not.
        self.normalised_size = 4 if self.angle_bins else self.code_size
        # Period of the angle code (radians) for the loss; None where the code is continuous.
        self.angle_period = math.pi if angle_encoding == "angle" else None

    @staticmethod
    def _roi_geometry(rois: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor, Tensor]:
        pw = rois[:, 2] - rois[:, 0]
        ph = rois[:, 3] - rois[:, 1]
        return rois[:, 0] + 0.5 * pw, rois[:, 1] + 0.5 * ph, pw, ph, torch.sqrt(pw * ph)

    def encode(self, grasps: Tensor, rois: Tensor) -> Tensor:
        """Grasps ``(R, 5)`` px/rad and their ROIs ``(R, 4)`` -> codes ``(R, D)``."""
        cx, cy, pw, ph, s = self._roi_geometry(rois)
        x, y, w, h, t = grasps.unbind(1)
        pos = [(x - cx) / pw, (y - cy) / ph, torch.log(w / s), torch.log(h / s)]
        if self.angle_bins:
            return torch.cat([torch.stack(pos, dim=1), self._bin_code(t)], dim=1)
        angle = ([wrap_angle(t)] if self.angle_encoding == "angle"
                 else [torch.cos(2 * t), torch.sin(2 * t)])
        return torch.stack(pos + angle, dim=1)

    def _bin_code(self, theta_rad: Tensor) -> Tensor:
        """Angles ``(R,)`` -> the bins code ``(R, 2B)``: offsets from every bin centre in bin
        widths, then the one-hot scores of the bin nearest θ modulo π."""
        b = self.angle_bins
        width = math.pi / b
        theta = wrap_angle(theta_rad)
        offsets = wrap_angle(theta[:, None] - angle_bin_centres(b).to(theta)[None, :]) / width
        nearest = torch.floor((theta + math.pi / 2) / width).long().clamp(0, b - 1)
        return torch.cat([offsets, F.one_hot(nearest, b).to(offsets)], dim=1)

    def decode(self, codes: Tensor, rois: Tensor) -> Tensor:
        """Codes ``(R, D)`` and ROIs ``(R, 4)`` -> grasps ``(R, 5)``, θ in ``[-π/2, π/2)``."""
        cx, cy, pw, ph, s = self._roi_geometry(rois)
        tw = codes[:, 2].clamp(-LOG_SIZE_CLIP, LOG_SIZE_CLIP)
        th = codes[:, 3].clamp(-LOG_SIZE_CLIP, LOG_SIZE_CLIP)
        if self.angle_bins:
            b = self.angle_bins
            best = codes[:, 4 + b:].argmax(dim=1, keepdim=True)
            offset = codes[:, 4:4 + b].gather(1, best)[:, 0]
            theta = angle_bin_centres(b).to(codes)[best[:, 0]] + offset * (math.pi / b)
        elif self.angle_encoding == "angle":
            theta = codes[:, 4]
        else:
            theta = 0.5 * torch.atan2(codes[:, 5], codes[:, 4])
        return torch.stack([cx + codes[:, 0] * pw, cy + codes[:, 1] * ph, torch.exp(tw) * s,
                            torch.exp(th) * s, wrap_angle(theta)], dim=1)


def nearest_grasps(rois: Tensor, objects: Tensor, grasps: Tensor,
                   grasp_object: Tensor) -> tuple[Tensor, Tensor]:
    """The regression target of each foreground ROI: of its matched object's grasps, the one
    whose centre is nearest the ROI's centre.

    One ROI regresses one rectangle (4.3.4), but an object has several. A fixed rule is needed
    so that the target does not jump between rectangles from step to step (which would teach the
    mean of several grasps, usually not a grasp at all). The nearest centre is the rectangle the
    ROI sees best; for a ground-truth-like ROI it is the grasp nearest the object's box centre,
    the same association rule 4.7.3 uses for the baselines.

    ``rois`` ``(R, 4)``, ``objects`` ``(R,)`` index into the image's boxes, ``grasps`` ``(G, 5)``,
    ``grasp_object`` ``(G,)``. Returns grasps ``(R, 5)`` and ``valid`` ``(R,)``: False where the
    object has no grasp (such ROIs get no grasp loss; their row is zero).
    """
    if grasps.shape[0] == 0:
        return rois.new_zeros((rois.shape[0], 5)), torch.zeros(
            rois.shape[0], dtype=torch.bool, device=rois.device)
    centres = 0.5 * (rois[:, :2] + rois[:, 2:])
    dist = torch.cdist(centres, grasps[:, :2].to(rois.dtype))  # (R, G)
    same = object_grasp_mask(objects, grasp_object)
    dist = dist.masked_fill(~same, math.inf)
    best = dist.argmin(dim=1)
    return grasps[best].to(rois.dtype), same.any(dim=1)


def cell_grasp_targets(rois: Tensor, objects: Tensor, grasps: Tensor, grasp_object: Tensor,
                       cells: int) -> tuple[Tensor, Tensor]:
    """The rectangle each cell of an ``S × S`` grid over each ROI regresses, for the cell output
    (``grasp_output="cells"``, :class:`oognet.model.heads.CellGraspHead`): of the matched
    object's rectangles whose centre falls in the cell, the one nearest the cell's centre (in
    cell units). Unlike the one target of :func:`nearest_grasps`, every rectangle of the object
    inside the ROI is some cell's target, as every rectangle marks GR-ConvNet's maps.

    ``rois`` ``(R, 4)``, ``objects`` ``(R,)``, ``grasps`` ``(G, 5)`` and ``grasp_object`` ``(G,)``
    as in :func:`nearest_grasps`; ``cells`` is ``S``. Returns the grasp index ``(R, S²)`` (cell
    ``i·S + j`` is row ``i``, column ``j``; 0 where not positive) and ``positive`` ``(R, S²)``.
    """
    r, g, s = rois.shape[0], grasps.shape[0], cells
    if g == 0:
        return (torch.zeros((r, s * s), dtype=torch.int64, device=rois.device),
                torch.zeros((r, s * s), dtype=torch.bool, device=rois.device))
    centres = grasps[:, :2].to(rois.dtype)
    size = (rois[:, 2:] - rois[:, :2])[:, None]  # (R, 1, 2)
    where = (centres[None] - rois[:, None, :2]) / size * s  # (R, G, 2) in cells
    cell = torch.floor(where)
    inside = ((cell >= 0) & (cell < s)).all(dim=2) & object_grasp_mask(objects, grasp_object)
    dist = ((where - cell - 0.5) ** 2).sum(dim=2).masked_fill(~inside, math.inf)
    flat = (cell[..., 1] * s + cell[..., 0]).clamp(0, s * s - 1).long()  # (R, G)
    cost = rois.new_full((r, s * s, g), math.inf)
    cost[torch.arange(r, device=rois.device)[:, None], flat,
         torch.arange(g, device=rois.device)[None, :]] = dist
    best_cost, best = cost.min(dim=2)
    positive = torch.isfinite(best_cost)
    return best.masked_fill(~positive, 0), positive


def object_grasp_mask(objects: Tensor, grasp_object: Tensor) -> Tensor:
    """``(R, G)`` True where grasp ``g`` belongs to the object ROI ``r`` is matched to;
    ``objects`` ``(R,)`` and ``grasp_object`` ``(G,)`` index the image's boxes."""
    return objects[:, None] == grasp_object[None, :]


def best_grasp_codes(pred: Tensor, candidates: Tensor, mask: Tensor,
                     angle_period: float | None = None, angle_bins: int = 0) -> Tensor:
    """Per ROI, the candidate target the prediction is nearest to in the grasp loss (eq. 4.9),
    so that L_grasp(pred, chosen) = min over candidates (``grasp_target="best"``).

    ``pred`` ``(F, D)`` and ``candidates`` ``(F, G, D)`` are normalised codes, ``mask``
    ``(F, G)`` marks each ROI's real candidates (at least one per row); ``angle_period`` and
    ``angle_bins`` as in :func:`oognet.model.loss.grasp_loss`. Returns ``(F, D)``. The choice is
    made without gradient: the gradient of a minimum is that of its smallest term.
    """
    f, g, d = candidates.shape
    if f == 0:
        return candidates.new_zeros((0, d))
    if not bool(mask.any(dim=1).all()):
        raise ValueError("best_grasp_codes needs at least one candidate per ROI")
    with torch.no_grad():
        cost = grasp_loss(pred.detach()[:, None].expand(f, g, d).reshape(-1, d),
                          candidates.reshape(-1, d), angle_period, angle_bins).reshape(f, g)
        best = cost.masked_fill(~mask, math.inf).argmin(dim=1)
    return candidates[torch.arange(f, device=candidates.device), best]


@dataclass(frozen=True)
class TargetStats:
    """Mean and standard deviation of the box codes ``(4,)`` and grasp codes ``(D,)``."""

    box_mean: Tensor
    box_std: Tensor
    grasp_mean: Tensor
    grasp_std: Tensor


def _jittered_rois(box: Tensor, n: int, min_iou: float, generator: torch.Generator) -> Tensor:
    """The box and up to ``n`` random shifts/rescales of it with IoU >= ``min_iou``: stand-ins
    for the foreground proposals the ROI heads are trained on (IoU >= 0.5, Fast R-CNN)."""
    w, h = box[2] - box[0], box[3] - box[1]
    c = 0.5 * (box[:2] + box[2:])
    shift = (torch.rand(n, 2, generator=generator) - 0.5) * 0.4 * torch.stack([w, h])
    scale = torch.exp((torch.rand(n, 2, generator=generator) - 0.5) * 0.6) * torch.stack([w, h])
    cand = torch.cat([c + shift - scale / 2, c + shift + scale / 2], dim=1)
    keep = box_iou(cand, box[None])[:, 0] >= min_iou
    return torch.cat([box[None], cand[keep]])


def fit_target_stats(targets: Iterable[Mapping[str, Tensor]], coder: GraspCoder,
                     jitter_per_object: int = 16, min_iou: float = 0.5,
                     seed: int = 0) -> TargetStats:
    """Statistics of the regression targets over a training set (4.4.3: targets are normalised
    to zero mean and unit variance), computed from each object's box and seeded jittered
    copies of it, with the target grasp chosen by :func:`nearest_grasps`.

    ``targets`` are detection-convention dicts with ``boxes`` ``(R, 4)``, ``grasps`` ``(G, 5)``
    and ``grasp_object`` ``(G,)``. A standard deviation of 0 (a constant code) becomes 1; codes
    past ``coder.normalised_size`` (the bins code's offsets and scores) keep mean 0 and std 1.
    ``grasp_target="best"`` uses the same statistics: they only set the units of the codes.
    """
    box_coder = BoxCoder(weights=(1.0, 1.0, 1.0, 1.0))
    generator = torch.Generator().manual_seed(seed)
    box_codes, grasp_codes = [], []
    for t in targets:
        boxes = t["boxes"].double()
        for k in range(boxes.shape[0]):
            rois = _jittered_rois(boxes[k], jitter_per_object, min_iou, generator)
            box_codes.append(box_coder.encode_single(boxes[k].expand_as(rois), rois))
            objects = torch.full((rois.shape[0],), k, dtype=torch.int64)
            g, valid = nearest_grasps(rois, objects, t["grasps"].double(), t["grasp_object"])
            grasp_codes.append(coder.encode(g[valid], rois[valid]))
    if not box_codes or sum(c.shape[0] for c in grasp_codes) < 2:
        raise ValueError("fit_target_stats needs at least one object with grasps in targets")
    b, g = torch.cat(box_codes), torch.cat(grasp_codes)

    def std(x: Tensor) -> Tensor:
        s = x.std(dim=0)
        return torch.where(s > 1e-6, s, torch.ones_like(s))

    g_mean, g_std = g.mean(0), std(g)
    g_mean[coder.normalised_size:], g_std[coder.normalised_size:] = 0.0, 1.0  # bins: as coded
    return TargetStats(b.mean(0).float(), std(b).float(), g_mean.float(), g_std.float())
