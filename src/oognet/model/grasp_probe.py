"""OOGNet's grasp branch on the true boxes: grasp errors told apart from detection errors.

mAPg (thesis 4.7.3) counts a detection only when both its box and its grasp are right, so a
low mAPg does not say which of the two failed. Here the grasp branch runs on each object's
ground-truth box with its true class, as it runs on a detection at inference
(:meth:`oognet.model.heads.OOGNetRoIHeads.grasp_codes`), and its grasp is scored with the
rectangle metric (eq. 4.18) against the object's rectangles. Two predictors that see the box
and the class but not the image stand beside it (:data:`PREDICTORS`):

* ``"training mean"``: the mean target code over the training images' true boxes
  (:func:`class_mean_codes`), decoded in each box: what a grasp branch that learned nothing
  but the training statistics would predict;
* ``"class mean"``: the same mean per class: what a per-class output (4.4.2) that learned only
  the class would predict.

For each predictor: the outcomes of its grasps under the rectangle metric, and its grasp loss
(eq. 4.9, the term training minimises, per :data:`~oognet.model.loss.GRASP_LOSS_PARTS`) against
each box's training target (the rectangle nearest the box centre, the ``"nearest"`` rule of
:mod:`oognet.model.targets`) and, summed, against the best-fitting of the object's rectangles
(the ``"best"`` rule). A model whose loss and outcomes sit at the class mean's has learned the
class's typical grasp and nothing of the object in view. For the cell output
(``grasp_output="cells"``) the nearest-rule loss is not its training target and is shown only
for comparison.

Beside the predictors, :func:`ambiguous_target_shares` says per class how often the nearest rule
has to pick between rectangles that are almost equally near the box centre but differ in
orientation by the metric's 30° or more (a cube's two grasps 90° apart): across objects such a
target switches between orientations, which can pull a regressed angle between them (at the
CPU budget the min-over-rectangles target, which switches nothing, did not lift those classes;
``docs/results/table_4_4_log.md``, seed-2 true-box block).

Shapes: ``R`` objects of an image, ``G`` rectangles of the image, ``N`` objects in all, ``D``
grasp code size, ``K`` classes.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor

from oognet.data.dataset import Sample
from oognet.metrics.rectangle import (
    ANGLE_TOLERANCE_RAD,
    GRASP_OUTCOMES,
    angle_difference_rad,
    grasp_outcome_and_angle_error,
)
from oognet.model.loss import GRASP_LOSS_PARTS, grasp_loss, grasp_loss_parts
from oognet.model.model import OOGNet, merge_rgbd
from oognet.model.postprocess import resize_grasps
from oognet.model.targets import best_grasp_codes, nearest_grasps, object_grasp_mask

PREDICTORS = ("OOGNet", "training mean", "class mean")


@dataclass(frozen=True)
class TrueBoxes:
    """One image's objects that have grasp rectangles.

    ``boxes`` ``(R, 4)`` their true boxes in the stored image's pixels, ``rois`` ``(R, 4)`` the
    same in the network input's pixels, ``labels`` ``(R,)`` their classes; ``nearest``
    ``(R, D)`` the normalised code of each box's training target; ``candidates`` ``(R, G, D)``
    every rectangle of the image coded relative to each box, ``mask`` ``(R, G)`` the box's own;
    ``rectangles`` each object's rectangles ``(M, 5)`` in the stored image's pixels; sizes
    (h, w) of the stored image and of the network input.
    """

    boxes: Tensor
    rois: Tensor
    labels: Tensor
    nearest: Tensor
    candidates: Tensor
    mask: Tensor
    rectangles: list[np.ndarray]
    original_size: tuple[int, int]
    input_size: tuple[int, int]


def objects_with_grasps(grasp_object: Tensor, n_objects: int) -> Tensor:
    """Indices of the image's ``n_objects`` boxes that own at least one of the rectangles
    (``grasp_object`` ``(G,)``: each rectangle's box)."""
    return torch.nonzero(torch.bincount(grasp_object, minlength=n_objects) > 0).squeeze(1)


def true_boxes(model: OOGNet, sample: Sample) -> tuple[TrueBoxes, Tensor]:
    """The objects of ``sample`` (a :class:`oognet.data.dataset.GraspDataset` item) with at least
    one rectangle, resized as the model's transform resizes the image, and the resized,
    normalised network input ``(1, 6, H', W')``. Objects without rectangles are left out:
    they have no grasp to score."""
    t = sample["target"]
    image = merge_rgbd(sample["rgb"], sample["depth3"])
    original = (int(image.shape[1]), int(image.shape[2]))
    batch, resized = model.transform([image], [{"boxes": t["boxes"].float()}])
    size = batch.image_sizes[0]
    grasps = resize_grasps(t["grasps"].float(), original, size)
    grasp_object = t["grasp_object"].long()
    keep = objects_with_grasps(grasp_object, len(t["boxes"]))
    rois = resized[0]["boxes"][keep]
    heads = model.roi_heads
    nearest, _ = nearest_grasps(rois, keep, grasps, grasp_object)

    def normalised(g: Tensor, r: Tensor) -> Tensor:
        return (heads.grasp_coder.encode(g, r) - heads.grasp_mean) / heads.grasp_std

    n, g, d = rois.shape[0], grasps.shape[0], heads.grasp_coder.code_size
    candidates = normalised(grasps.repeat(n, 1), rois.repeat_interleave(g, dim=0))
    stored = t["grasps"].double().numpy()
    objects = grasp_object.numpy()
    return TrueBoxes(boxes=t["boxes"][keep].float(), rois=rois, labels=t["labels"][keep].long(),
                     nearest=normalised(nearest, rois), candidates=candidates.reshape(n, g, d),
                     mask=keep[:, None] == grasp_object[None, :],
                     rectangles=[stored[objects == int(k)] for k in keep], original_size=original,
                     input_size=(int(size[0]), int(size[1]))), batch.tensors


def decode_in_image(model: OOGNet, boxes: TrueBoxes, codes: Tensor) -> np.ndarray:
    """Normalised codes ``(R, D)`` of ``boxes``' objects -> grasps ``(R, 5)`` in the stored
    image's pixels, as inference decodes them."""
    heads = model.roi_heads
    grasps = heads.grasp_decoder(codes * heads.grasp_std + heads.grasp_mean, boxes.rois)
    return resize_grasps(grasps, boxes.input_size, boxes.original_size).double().numpy()


def mean_code(model: OOGNet, codes: Tensor) -> Tensor:
    """The mean of normalised codes ``(N, D)`` -> ``(D,)``. For the ``"angle"`` code θ's mean is
    circular (half the angle of the mean of ``(cos 2θ, sin 2θ)``), since θ and θ + π are one
    grasp; the other codes are averaged as they are."""
    if not len(codes):
        raise ValueError("mean_code needs at least one code")
    heads = model.roi_heads
    mean = codes.mean(dim=0)
    if heads.grasp_coder.angle_encoding == "angle":
        theta = 2 * (codes[:, 4] * heads.grasp_std[4] + heads.grasp_mean[4])
        mean_theta = 0.5 * torch.atan2(theta.sin().mean(), theta.cos().mean())
        mean[4] = (mean_theta - heads.grasp_mean[4]) / heads.grasp_std[4]
    return mean


def class_mean_codes(model: OOGNet, frames: Iterable[TrueBoxes], num_classes: int
                     ) -> tuple[Tensor, Tensor]:
    """The mean target code (:func:`mean_code`) of the true boxes in ``frames`` (the training
    images), ``(D,)``, and that of each class ``1..K``, ``(K, D)`` (row ``u - 1`` is class
    ``u``; a class without training objects gets the overall mean)."""
    frames = list(frames)
    if not frames:
        raise ValueError("class_mean_codes needs at least one image")
    codes, labels = torch.cat([f.nearest for f in frames]), torch.cat([f.labels for f in frames])
    overall = mean_code(model, codes)
    per_class = overall.repeat(num_classes, 1)
    for u in range(1, num_classes + 1):
        if bool((labels == u).any()):
            per_class[u - 1] = mean_code(model, codes[labels == u])
    return overall, per_class


AMBIGUITY_MARGIN = 0.1  # of the box's shorter side: "almost as near" for ambiguous_targets


def ambiguous_targets(sample: Sample, margin: float = AMBIGUITY_MARGIN) -> tuple[Tensor, Tensor]:
    """Per object of ``sample`` with rectangles, whether its nearest-rule target (the rectangle
    nearest its true box's centre, :func:`oognet.model.targets.nearest_grasps`) is ambiguous:
    another of its rectangles, turned by 30° or more against it (the metric's tolerance, 4.7.3),
    has a centre at most ``margin`` × the box's shorter side further from the box centre.
    Returns the objects' labels ``(R,)`` and the flags ``(R,)`` (bool), in the stored image's
    pixels, so independent of any model."""
    t = sample["target"]
    grasps, grasp_object = t["grasps"].double(), t["grasp_object"].long()
    keep = objects_with_grasps(grasp_object, len(t["boxes"]))
    boxes = t["boxes"][keep].double()
    target, _ = nearest_grasps(boxes, keep, grasps, grasp_object)
    centres = 0.5 * (boxes[:, :2] + boxes[:, 2:])
    further = (torch.cdist(centres, grasps[:, :2])
               - torch.linalg.vector_norm(target[:, :2] - centres, dim=1, keepdim=True))  # (R, G)
    near = further <= margin * (boxes[:, 2:] - boxes[:, :2]).min(dim=1, keepdim=True).values
    turned = torch.from_numpy(angle_difference_rad(grasps[None, :, 4].numpy(),
                                                   target[:, 4:].numpy())) >= ANGLE_TOLERANCE_RAD
    own = object_grasp_mask(keep, grasp_object)
    return t["labels"][keep].long(), (own & near & turned).any(dim=1)


def ambiguous_target_shares(samples: Iterable[Sample], num_classes: int,
                            margin: float = AMBIGUITY_MARGIN) -> np.ndarray:
    """Share (%) of each class's objects ``1..K`` with rectangles whose nearest-rule target is
    ambiguous (:func:`ambiguous_targets`) over ``samples``, ``(K,)``; NaN for a class without
    such objects."""
    counts, ambiguous = np.zeros(num_classes), np.zeros(num_classes)
    for s in samples:
        labels, flags = ambiguous_targets(s, margin)
        np.add.at(counts, labels.numpy() - 1, 1)
        np.add.at(ambiguous, labels.numpy() - 1, flags.numpy())
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(counts > 0, 100 * ambiguous / counts, math.nan)


NO_GRASP = "no grasp"  # an object its predictor gave no grasp (the association found none)
OUTCOMES = (*GRASP_OUTCOMES, NO_GRASP)


@dataclass(frozen=True)
class ProbeScore:
    """One predictor on the true boxes, per object ``(N,)``: its outcome (one of
    :data:`OUTCOMES`), its class, and its grasp's orientation error in degrees (NaN where the
    grasp overlaps none of its object's rectangles or none was given); for a predictor of
    OOGNet's codes, the grasp loss per part against the nearest-rule target ``(N, 5)`` and
    against the best-fitting rectangle ``(N,)`` (``None`` otherwise)."""

    outcome: np.ndarray
    labels: np.ndarray
    angle_error_deg: np.ndarray
    loss_parts: np.ndarray | None = None
    loss_best: np.ndarray | None = None

    @property
    def outcomes(self) -> dict[str, int]:
        """Objects per outcome, in the order of :data:`OUTCOMES`."""
        return {o: int((self.outcome == o).sum()) for o in OUTCOMES}

    @property
    def angle_errors_deg(self) -> np.ndarray:
        """The orientation errors (degrees) of the grasps that overlap a rectangle."""
        return self.angle_error_deg[~np.isnan(self.angle_error_deg)]

    @property
    def n_objects(self) -> int:
        return len(self.outcome)

    @property
    def success(self) -> float:
        """Fraction of objects whose grasp passes the rectangle metric (eq. 4.18)."""
        return self.outcomes["correct"] / self.n_objects if self.n_objects else math.nan

    def of_class(self, label: int) -> ProbeScore:
        """The objects of class ``label`` alone."""
        keep = self.labels == label
        return ProbeScore(self.outcome[keep], self.labels[keep], self.angle_error_deg[keep],
                          None if self.loss_parts is None else self.loss_parts[keep],
                          None if self.loss_best is None else self.loss_best[keep])


def grasp_outcomes(grasps: Iterable[np.ndarray | None], rectangles: Iterable[np.ndarray],
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Per object its grasp ``(5,)`` (``None``: none given) against its rectangles ``(M, 5)``,
    both in the stored image's pixels -> its outcome (one of :data:`OUTCOMES`) and its
    orientation error in degrees, NaN where the grasp overlaps no rectangle
    (:func:`oognet.metrics.rectangle.grasp_outcome_and_angle_error`), each ``(N,)``."""
    outcomes, errors = [], []
    for grasp, rects in zip(grasps, rectangles, strict=True):
        outcome, error = ((NO_GRASP, math.nan) if grasp is None
                          else grasp_outcome_and_angle_error(grasp, rects))
        outcomes.append(outcome)
        errors.append(math.degrees(error))
    return np.array(outcomes, dtype=object), np.array(errors, dtype=float)


def score_codes(model: OOGNet, frames: Sequence[TrueBoxes], codes: Sequence[Tensor]
                ) -> ProbeScore:
    """Score normalised codes ``(R, D)``, one tensor per frame, of the frames' objects."""
    heads = model.roi_heads
    period, bins = heads.angle_period(), heads.grasp_coder.angle_bins
    grasps, rectangles, parts, best = [], [], [], []
    for frame, c in zip(frames, codes, strict=True):
        grasps.extend(decode_in_image(model, frame, c))
        rectangles.extend(frame.rectangles)
        parts.append(grasp_loss_parts(c, frame.nearest, period, bins))
        target = best_grasp_codes(c, frame.candidates, frame.mask, period, bins)
        best.append(grasp_loss(c, target, period, bins))
    outcomes, errors = grasp_outcomes(grasps, rectangles)
    labels = torch.cat([f.labels for f in frames]).numpy()
    return ProbeScore(outcomes, labels, errors, torch.cat(parts).double().numpy(),
                      torch.cat(best).double().numpy())


@torch.no_grad()
def probe_true_boxes(model: OOGNet, test: Iterable[Sample], train: Iterable[Sample],
                     num_classes: int) -> dict[str, ProbeScore]:
    """:data:`PREDICTORS` scored on the true boxes of the ``test`` samples; ``train`` gives the
    class means (:func:`class_mean_codes`). The model is put in eval mode."""
    model.eval()
    overall, per_class = class_mean_codes(model, (true_boxes(model, s)[0] for s in train),
                                          num_classes)
    frames, predicted = [], []
    for s in test:
        frame, image = true_boxes(model, s)
        features = model.backbone(image)
        predicted.append(model.roi_heads.grasp_codes(features, [frame.rois],
                                                     [frame.input_size], [frame.labels]))
        frames.append(frame)
    if not frames:
        raise ValueError("probe_true_boxes needs at least one test image")
    return {
        "OOGNet": score_codes(model, frames, predicted),
        "training mean": score_codes(model, frames, [overall.expand_as(f.nearest)
                                                     for f in frames]),
        "class mean": score_codes(model, frames, [per_class[f.labels - 1] for f in frames]),
    }


def probe_rows(scores: dict[str, ProbeScore]) -> list[dict[str, float | int | str]]:
    """One table row per predictor: objects, outcome shares (%; ``correct_pct`` is the success
    rate), median orientation error of the overlapping grasps (degrees), and, NaN for a
    predictor without codes, the mean loss per part and in all against the nearest-rule target
    and the mean loss against the best-fitting rectangle."""
    rows = []
    for name, s in scores.items():
        n = max(s.n_objects, 1)
        row: dict[str, float | int | str] = {"predictor": name, "objects": s.n_objects}
        row.update({f"{o.replace(' ', '_')}_pct": 100 * s.outcomes[o] / n for o in OUTCOMES})
        row["median_angle_error_deg"] = (float(np.median(s.angle_errors_deg))
                                         if len(s.angle_errors_deg) else math.nan)
        parts = (np.full((1, len(GRASP_LOSS_PARTS)), math.nan) if s.loss_parts is None
                 else s.loss_parts)
        row.update({f"loss_{p}": float(parts[:, i].mean())
                    for i, p in enumerate(GRASP_LOSS_PARTS)})
        row["loss_nearest"] = float(parts.sum(axis=1).mean())
        row["loss_best"] = math.nan if s.loss_best is None else float(s.loss_best.mean())
        rows.append(row)
    return rows


def per_class_rows(scores: dict[str, ProbeScore], class_names: Sequence[str]
                   ) -> list[dict[str, float | int | str]]:
    """:func:`probe_rows` of each class's objects, a ``"class"`` column first (class ``u`` is
    ``class_names[u - 1]``): which objects a predictor grasps and which it misses. Classes
    without test objects are left out."""
    rows = []
    for u, name in enumerate(class_names, start=1):
        subset = {p: s.of_class(u) for p, s in scores.items()}
        if any(s.n_objects for s in subset.values()):
            rows.extend({"class": name, **r} for r in probe_rows(subset))
    return rows
