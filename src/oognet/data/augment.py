"""Data augmentation of thesis 4.6.2: random rotation, translation, background colour change,
noise, saturation, illumination and hue, applied consistently to the RGB and depth images, the
masks, the boxes (recomputed from the warped masks) and the grasp rectangles (centres move with
the image, θ turns with it)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
import torch

from oognet.data.dataset import Sample
from oognet.metrics.rectangle import wrap_angle_rad


@dataclass(frozen=True)
class AugmentConfig:
    """Ranges of the random changes; a zero range turns that change off."""

    rotation_deg: float = 180.0  # uniform in ±rotation_deg about the image centre
    translation_frac: float = 0.1  # uniform shift in ± this fraction of width / height
    background_prob: float = 0.5  # chance to tint the non-object pixels towards a colour
    background_strength: tuple[float, float] = (0.3, 0.8)
    hue_deg: float = 10.0  # hue shift in ± degrees
    saturation: tuple[float, float] = (0.7, 1.3)  # saturation factor range
    illumination: tuple[float, float] = (0.7, 1.3)  # brightness (HSV value) factor range
    rgb_noise_std: float = 5.0  # Gaussian noise on RGB, 0-255 units
    depth_noise_std_m: float = 0.002  # Gaussian noise on depth, metres


def _affine(rng: np.random.Generator, cfg: AugmentConfig, h: int, w: int) -> np.ndarray:
    """Random 2x3 pixel map: rotation about the centre, then a translation."""
    angle_deg = rng.uniform(-cfg.rotation_deg, cfg.rotation_deg)
    m = cv2.getRotationMatrix2D(((w - 1) / 2, (h - 1) / 2), angle_deg, 1.0)
    m[:, 2] += rng.uniform(-1, 1, 2) * cfg.translation_frac * np.array([w, h])
    return m


def warp_grasps(grasps: np.ndarray, m: np.ndarray) -> np.ndarray:
    """Move ``(G, 5)`` grasps (θ radians) by the rigid 2x3 pixel map ``m`` of cv2 (which puts
    pixel centres at integers; grasp centres are continuous, pixel i spans [i, i + 1))."""
    g = np.asarray(grasps, dtype=np.float64).reshape(-1, 5).copy()
    g[:, :2] = (g[:, :2] - 0.5) @ m[:, :2].T + m[:, 2] + 0.5
    d = np.stack([np.cos(g[:, 4]), np.sin(g[:, 4])], axis=1) @ m[:, :2].T
    g[:, 4] = wrap_angle_rad(np.arctan2(d[:, 1], d[:, 0]))
    return g


def _colour(rgb: np.ndarray, objects: np.ndarray, rng: np.random.Generator,
            cfg: AugmentConfig) -> np.ndarray:
    """Background tint, then hue / saturation / illumination, then noise; uint8 in and out."""
    out = rgb.astype(np.float32)
    if rng.random() < cfg.background_prob:
        a = rng.uniform(*cfg.background_strength)
        tint = rng.uniform(0, 255, 3).astype(np.float32)
        out[~objects] = (1 - a) * out[~objects] + a * tint
    hsv = cv2.cvtColor(np.clip(out, 0, 255).astype(np.uint8), cv2.COLOR_RGB2HSV).astype(np.float32)
    hsv[..., 0] = (hsv[..., 0] + rng.uniform(-cfg.hue_deg, cfg.hue_deg) / 2) % 180  # cv2: 0-179
    hsv[..., 1] *= rng.uniform(*cfg.saturation)
    hsv[..., 2] *= rng.uniform(*cfg.illumination)
    out = cv2.cvtColor(np.clip(hsv, 0, 255).astype(np.uint8), cv2.COLOR_HSV2RGB).astype(np.float32)
    out += rng.normal(0, cfg.rgb_noise_std, out.shape) if cfg.rgb_noise_std > 0 else 0
    return np.clip(np.round(out), 0, 255).astype(np.uint8)


def augment(sample: Sample, rng: np.random.Generator, cfg: AugmentConfig) -> Sample:
    """Augmented copy of a numpy sample (see :meth:`GraspDataset.raw`).

    Objects the warp pushes wholly out of view are removed with their grasps, and grasps whose
    centre leaves the image are removed: that is what the camera would see, not a malformed
    annotation.
    """
    rgb, depth, t = sample["rgb"], sample["depth_m"], sample["target"]
    h, w = rgb.shape[:2]
    m = _affine(rng, cfg, h, w)
    size = (w, h)
    rgb = cv2.warpAffine(rgb, m, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    depth = cv2.warpAffine(depth, m, size, flags=cv2.INTER_NEAREST,
                           borderMode=cv2.BORDER_CONSTANT, borderValue=math.nan)
    masks = np.stack([cv2.warpAffine(mk, m, size, flags=cv2.INTER_NEAREST) for mk in t["masks"]]
                     ) if len(t["masks"]) else t["masks"]
    grasps = warp_grasps(t["grasps"], m)
    inside = ((grasps[:, 0] >= 0) & (grasps[:, 0] < w) & (grasps[:, 1] >= 0) & (grasps[:, 1] < h))
    keep_obj = masks.reshape(len(masks), -1).any(axis=1)
    keep_g = inside & keep_obj[t["grasp_object"]]
    new_index = np.cumsum(keep_obj) - 1
    masks = masks[keep_obj]
    boxes = np.zeros((len(masks), 4), dtype=np.float32)
    for k, mk in enumerate(masks):
        ys, xs = np.nonzero(mk)
        boxes[k] = [xs.min(), ys.min(), xs.max() + 1, ys.max() + 1]
    rgb = _colour(rgb, masks.any(axis=0) if len(masks) else np.zeros((h, w), bool), rng, cfg)
    if cfg.depth_noise_std_m > 0:
        depth = depth + rng.normal(0, cfg.depth_noise_std_m, depth.shape).astype(np.float32)
    target = {**t, "boxes": boxes, "labels": t["labels"][keep_obj], "masks": masks,
              "ann_ids": t["ann_ids"][keep_obj], "grasps": grasps[keep_g].astype(np.float32),
              "grasp_object": new_index[t["grasp_object"][keep_g]].astype(np.int64)}
    return {**sample, "rgb": rgb, "depth_m": depth, "target": target}


class GraspAugment:
    """Dataset transform: draws its random numbers from torch's generator, so that runs are
    reproducible under ``lightning.seed_everything(seed, workers=True)`` and differ per epoch."""

    def __init__(self, cfg: AugmentConfig | None = None, seed: int = 0) -> None:
        self.cfg = cfg or AugmentConfig()
        self.seed = seed

    def __call__(self, sample: Sample, index: int) -> Sample:
        draw = int(torch.randint(0, 2**31 - 1, (1,)).item())
        return augment(sample, np.random.default_rng((self.seed, index, draw)), self.cfg)
