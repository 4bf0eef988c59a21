"""The rectangle metric for grasps (thesis 4.7.3, eq. 4.18; Jiang et al. 2011, Lenz et al. 2015).

A grasp is the 5-D rectangle ``(x, y, w, h, θ)`` of eq. 4.7 / Fig. 4.4, in image pixels: centre
``(x, y)``, gripper opening ``w`` measured along the direction ``(cos θ, sin θ)``, plate height
``h`` across it, and ``θ`` in radians from the image's +x axis towards its +y axis (y points down,
so a positive ``θ`` turns clockwise on screen). A rectangle is unchanged by ``θ -> θ + π``.

Intersections are exact: shapely (GEOS) clips the two convex polygons, which does not suffer from
the miscounts of ``cv2.rotatedRectangleIntersection`` on nearly identical rectangles.
"""

from __future__ import annotations

import math

import numpy as np
import shapely

ANGLE_TOLERANCE_RAD = math.radians(30.0)  # 4.7.3: orientation difference under 30°
JACCARD_THRESHOLD = 0.25  # 4.7.3: Jaccard index (eq. 4.18) above 0.25


def _as_grasps(grasps: np.ndarray) -> np.ndarray:
    """Validate grasps as an ``(N, 5)`` float array; degenerate or non-finite ones raise."""
    arr = np.asarray(grasps, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 5:
        raise ValueError(f"grasps must have shape (N, 5) as (x, y, w, h, theta), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError("grasp rectangle has a non-finite value")
    bad = np.flatnonzero((arr[:, 2] <= 0) | (arr[:, 3] <= 0))
    if bad.size:
        raise ValueError(f"degenerate grasp rectangle (w or h <= 0) at rows {bad.tolist()}")
    return arr


def wrap_angle_rad(theta_rad: np.ndarray | float) -> np.ndarray:
    """Map angles to ``[-π/2, π/2)``: a grasp rectangle is symmetric under a half turn."""
    return (np.asarray(theta_rad) + math.pi / 2) % math.pi - math.pi / 2


def angle_difference_rad(a_rad: np.ndarray | float, b_rad: np.ndarray | float) -> np.ndarray:
    """Orientation difference modulo π, in ``[0, π/2]`` (so 89° and −89° differ by 2°)."""
    d = np.abs(np.asarray(a_rad) - np.asarray(b_rad)) % math.pi
    return np.minimum(d, math.pi - d)


def grasp_corners(grasps: np.ndarray) -> np.ndarray:
    """Corners ``(N, 4, 2)`` in pixels, in order around the rectangle.

    Corners 0→1 run along the opening ``w`` (one plate closes from edge 1-2, the other from 3-0).
    """
    g = _as_grasps(grasps)
    x, y, w, h, t = g.T
    u = np.stack([np.cos(t), np.sin(t)], axis=-1) * (w / 2)[:, None]  # along the opening
    v = np.stack([-np.sin(t), np.cos(t)], axis=-1) * (h / 2)[:, None]  # along the plates
    c = np.stack([x, y], axis=-1)
    return np.stack([c - u - v, c + u - v, c + u + v, c - u + v], axis=1)


def corners_to_grasps(corners: np.ndarray) -> np.ndarray:
    """Invert :func:`grasp_corners`: ``(N, 4, 2)`` corners -> ``(N, 5)`` grasps.

    Edge 0→1 gives the opening ``w`` and ``θ``, edge 1→2 the plate height ``h``. Used by the
    Cornell-style importers, whose files list four corners per rectangle.
    """
    p = np.asarray(corners, dtype=np.float64).reshape(-1, 4, 2)
    if not np.isfinite(p).all():
        raise ValueError("grasp corners contain a non-finite value")
    d01 = p[:, 1] - p[:, 0]
    d12 = p[:, 2] - p[:, 1]
    centre = p.mean(axis=1)
    theta = wrap_angle_rad(np.arctan2(d01[:, 1], d01[:, 0]))
    out = np.column_stack([centre, np.hypot(*d01.T), np.hypot(*d12.T), theta])
    return _as_grasps(out)


def grasp_polygons(grasps: np.ndarray) -> np.ndarray:
    """Shapely polygons, one per grasp (an object array of shape ``(N,)``)."""
    return shapely.polygons(grasp_corners(grasps))


def jaccard_matrix(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Jaccard index (eq. 4.18) ``|g ∩ G| / |g ∪ G|`` for every pair, shape ``(N, M)``."""
    pp, gp = grasp_polygons(pred), grasp_polygons(gt)
    a, b = np.meshgrid(pp, gp, indexing="ij")
    inter = shapely.area(shapely.intersection(a, b))
    union = shapely.area(a) + shapely.area(b) - inter
    return inter / union


def _conditions(pred: np.ndarray, gt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The quantities of 4.7.3's two conditions for every pair, ``(N, M)`` each: the
    orientation difference modulo π (rad; the condition is < 30°) and whether the Jaccard
    index (eq. 4.18) is above 0.25."""
    p, g = _as_grasps(pred), _as_grasps(gt)
    diff = angle_difference_rad(p[:, 4][:, None], g[:, 4][None, :])
    return diff, jaccard_matrix(p, g) > JACCARD_THRESHOLD


def correct_matrix(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Boolean ``(N, M)``: does prediction i pass the rectangle metric against ground truth j."""
    diff, overlaps = _conditions(pred, gt)
    return (diff < ANGLE_TOLERANCE_RAD) & overlaps


GRASP_OUTCOMES = ("correct", "angle", "overlap", "both")


def grasp_outcome_and_angle_error(pred: np.ndarray, gt: np.ndarray) -> tuple[str, float]:
    """:func:`grasp_outcome` and :func:`overlap_angle_error_rad` of one grasp from one
    intersection of its polygon with each rectangle."""
    if len(gt) == 0:
        return "both", math.nan
    diff, overlaps = (c[0] for c in _conditions(pred, gt))
    if overlaps.any():
        error = float(diff[overlaps].min())
        return ("correct" if error < ANGLE_TOLERANCE_RAD else "angle"), error
    return ("overlap" if (diff < ANGLE_TOLERANCE_RAD).any() else "both"), math.nan


def grasp_outcome(pred: np.ndarray, gt: np.ndarray) -> str:
    """Which condition of 4.7.3 one predicted grasp ``(5,)`` fails against its object's
    rectangles ``(M, 5)``: ``"correct"`` (both hold for some rectangle), ``"angle"`` (some
    rectangle overlaps enough, Jaccard > 0.25, but none of those within 30°), ``"overlap"``
    (some rectangle is within 30°, none overlaps enough) or ``"both"`` (no rectangle meets
    either; also for an object without rectangles)."""
    return grasp_outcome_and_angle_error(pred, gt)[0]


def overlap_angle_error_rad(pred: np.ndarray, gt: np.ndarray) -> float:
    """Orientation error of one predicted grasp ``(5,)`` against the rectangles ``(M, 5)``
    that it overlaps enough (Jaccard > 0.25, 4.7.3): the smallest orientation difference
    modulo π among them, in ``[0, π/2]``; NaN when it overlaps none. The grasp is
    ``"correct"`` exactly when this is under 30° and ``"angle"`` off when it is 30° or more
    (:func:`grasp_outcome`), so the error spreads those two outcomes over a scale."""
    return grasp_outcome_and_angle_error(pred, gt)[1]


def is_grasp_correct(pred: np.ndarray, gt: np.ndarray) -> bool:
    """4.7.3: a predicted grasp is correct if some ground-truth rectangle of its object matches."""
    if len(gt) == 0:
        return False
    return bool(correct_matrix(pred, gt).any())
