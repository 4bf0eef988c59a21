"""Grasp rectangles from the renderer's ground truth: an antipodal analysis of an object's
visible mask and depth (the "comprehensive subset of good candidates" of 4.6.1).

For sampled centres on the mask and 12 closing directions, the closing line is traced to the
mask's edge on both sides. A candidate is kept if:

* both contacts are antipodal: the outward edge normal lies within the friction cone of the
  closing direction on each side;
* the plates have room: every pixel of each plate's footprint just outside the contact is off
  this object and not on another object (so the edge is a real object edge, not an occlusion
  by a neighbour, and the plate does not collide with one);
* the gripper can close on it: the opening (span + clearance on both sides) is at most the
  gripper's stroke, converted to pixels at the object's depth.

The rectangle is centred between the two contacts, ``w`` is the opening and ``h`` the plate
size in pixels at that depth (4.3.4, eq. 4.7). Near-duplicates are thinned out greedily.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from oognet.metrics.rectangle import angle_difference_rad, wrap_angle_rad


@dataclass(frozen=True)
class ParallelGripper:
    """A parallel-plate gripper; sizes in metres."""

    max_opening_m: float = 0.085
    plate_height_m: float = 0.02  # plate extent across the closing direction (h)
    plate_depth_m: float = 0.008  # plate thickness along the closing direction
    clearance_m: float = 0.008  # free space wanted beyond each contact
    friction_cone_rad: float = math.radians(25.0)


def _lookup(image: np.ndarray, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(inside, value)``: whether integer pixels ``(x, y)`` (any shape) lie in the boolean
    ``image`` and its value there (``False`` outside)."""
    h, w = image.shape
    inside = (x >= 0) & (x < w) & (y >= 0) & (y < h)
    flat = np.clip(y, 0, h - 1) * w + np.clip(x, 0, w - 1)
    return inside, inside & image.ravel()[flat]


def _trace(mask: np.ndarray, start: np.ndarray, direction: np.ndarray,
           max_len_px: int) -> np.ndarray:
    """Steps ``(N,)`` from ``start`` (N, 2) along ``direction`` (N, 2) staying on the mask."""
    steps = np.arange(1, max_len_px + 1)
    # x and y apart: a trailing axis of 2 makes numpy's loops slow (same values per element)
    x = np.rint(start[:, :1] + direction[:, :1] * steps).astype(int)
    y = np.rint(start[:, 1:] + direction[:, 1:] * steps).astype(int)
    off = ~_lookup(mask, x, y)[1]
    first_off = np.where(off.any(axis=1), off.argmax(axis=1), max_len_px)
    return first_off  # number of on-mask steps before leaving it (step first_off + 1 is off)


SMOOTH_SIGMA_PX = 2.0  # Gaussian that turns the mask's edge into a normal field
_BOX_MARGIN_PX = 12  # > the Gaussian's reach (4 sigma) + the gradient's and rounding's 1 px each


def _mask_box(mask: np.ndarray, margin_px: int) -> tuple[tuple[int, int], tuple[int, int]] | None:
    """Row and column ranges ``((r0, r1), (c0, c1))`` of the mask's extent grown by
    ``margin_px`` and clipped to the image; ``None`` for an empty mask."""
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if rows.size == 0:
        return None
    h, w = mask.shape
    return ((max(int(rows[0]) - margin_px, 0), min(int(rows[-1]) + margin_px + 1, h)),
            (max(int(cols[0]) - margin_px, 0), min(int(cols[-1]) + margin_px + 1, w)))


def _smoothed_gradient(mask: np.ndarray, box: tuple[tuple[int, int], tuple[int, int]]
                       ) -> tuple[np.ndarray, np.ndarray]:
    """``np.gradient`` of the Gaussian-smoothed mask on ``box`` only: (gy, gx) of the box's
    shape, equal to the whole image's at every pixel one or more inside the box's edges.

    The filter's reflection at a box edge inside the image mirrors zeros, as the image holds
    there, so the values are the same (the same sums in the same order); a box edge on the
    image's edge is the image's own. An object's box is a few percent of a 640 x 480 image.
    """
    (r0, r1), (c0, c1) = box
    smooth = ndimage.gaussian_filter(mask[r0:r1, c0:c1].astype(float), SMOOTH_SIGMA_PX)
    gy, gx = np.gradient(smooth)
    return gy, gx


def antipodal_grasps(mask: np.ndarray, others: np.ndarray, depth_m: np.ndarray, fx_px: float,
                     rng: np.random.Generator, gripper: ParallelGripper | None = None,
                     n_centres: int = 80, n_angles: int = 12, max_grasps: int = 8) -> np.ndarray:
    """Good grasps ``(G, 5)`` (x, y, w, h px, θ rad) for one object, centres in COCO's
    continuous pixel coordinates (pixel column i spans [i, i + 1)).

    ``mask``: the object's visible pixels; ``others``: pixels of any other object;
    ``depth_m``: clean depth used to convert metres to pixels.
    """
    g = gripper or ParallelGripper()
    box = _mask_box(mask, _BOX_MARGIN_PX)
    if box is None:
        return np.zeros((0, 5))
    (r0, r1), (c0, c1) = box
    ys, xs = np.nonzero(ndimage.binary_erosion(mask[r0:r1, c0:c1], iterations=2))
    if xs.size == 0:
        return np.zeros((0, 5))
    ys, xs = ys + r0, xs + c0  # np.nonzero's row-major order, as on the whole image
    z_m = float(np.median(depth_m[mask]))
    px = fx_px / z_m  # pixels per metre at the object
    max_open_px, plate_h_px = g.max_opening_m * px, g.plate_height_m * px
    clear_px, plate_d_px = g.clearance_m * px, g.plate_depth_m * px
    pick = rng.choice(xs.size, size=min(n_centres, xs.size), replace=False)
    centres = np.stack([xs[pick], ys[pick]], axis=1).astype(float)
    thetas = np.arange(n_angles) * math.pi / n_angles
    c = np.repeat(centres, n_angles, axis=0)
    t = np.tile(thetas, len(centres))
    d = np.stack([np.cos(t), np.sin(t)], axis=1)
    reach = int(max_open_px) + 2
    fwd, back = _trace(mask, c, d, reach), _trace(mask, c, -d, reach)
    p2, p1 = c + d * (fwd[:, None] + 1), c - d * (back[:, None] + 1)  # first off-mask points
    span = fwd + back + 1  # on-mask pixels along the closing line: the width to grip
    opening = span + 2 * clear_px
    ok = (fwd < reach) & (back < reach) & (opening <= max_open_px)

    gy, gx = _smoothed_gradient(mask, box)
    normal_ok = np.ones(len(c), dtype=bool)
    for p, sign in ((p2, 1.0), (p1, -1.0)):  # outward normal = -grad; should point along ±d
        # the last on-mask pixel, inside the box; a contact that was never reached (the trace
        # ran to ``reach``) may fall outside it, is clipped there and rejected by ``ok``
        q = np.clip(np.rint(p - sign * d).astype(int), [c0, r0], [c1 - 1, r1 - 1]) - [c0, r0]
        n = -np.stack([gx[q[:, 1], q[:, 0]], gy[q[:, 1], q[:, 0]]], axis=1)
        cos = (n * d * sign).sum(axis=1) / (np.linalg.norm(n, axis=1) + 1e-12)
        normal_ok &= cos > math.cos(g.friction_cone_rad)
    ok &= normal_ok

    # plate footprints beyond each contact: off this object, off every other object
    perp = np.stack([-d[:, 1], d[:, 0]], axis=1)
    blocked = mask | others
    a = np.linspace(0.0, clear_px + plate_d_px, 4)[:, None]  # 4 x 5 footprint samples
    b = np.linspace(-plate_h_px / 2, plate_h_px / 2, 5)[None, :]
    free = np.ones(len(c), dtype=bool)
    for p, sign in ((p2, 1.0), (p1, -1.0)):
        sd = sign * d
        qx = np.rint(p[:, :1, None] + sd[:, :1, None] * a + perp[:, :1, None] * b).astype(int)
        qy = np.rint(p[:, 1:, None] + sd[:, 1:, None] * a + perp[:, 1:, None] * b).astype(int)
        inside, hit = _lookup(blocked, qx, qy)
        free &= ~(hit | ~inside).any(axis=(1, 2))  # a plate outside the image is not free
    ok &= free

    mid = (p1 + p2) / 2 + 0.5  # to continuous coordinates: pixel (i, j) covers [i, i + 1)
    on = mask[np.clip(np.floor(mid[:, 1]).astype(int), 0, mask.shape[0] - 1),
              np.clip(np.floor(mid[:, 0]).astype(int), 0, mask.shape[1] - 1)]
    ok &= on
    idx = np.flatnonzero(ok)
    # prefer grasps whose centre is near the mask's centre line, i.e. balanced spans
    order = idx[np.argsort(np.abs(fwd[idx] - back[idx]) / np.maximum(span[idx], 1),
                           kind="stable")]
    chosen: list[int] = []
    for i in order:
        if all(np.linalg.norm(mid[i] - mid[j]) > 0.25 * opening[j]
               or angle_difference_rad(t[i], t[j]) > math.radians(20) for j in chosen):
            chosen.append(int(i))
        if len(chosen) == max_grasps:
            break
    out = np.column_stack([mid[chosen], opening[chosen], np.full(len(chosen), plate_h_px),
                           wrap_angle_rad(t[chosen])])
    return out.reshape(-1, 5)
