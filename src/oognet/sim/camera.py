"""A top-down Kinect v1-like RGB-D camera for pybullet: intrinsics, rendering and depth noise."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as pb
from scipy import ndimage


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics in pixels; defaults are the usual Kinect v1 values (640x480,
    f = 525 px, centre (319.5, 239.5))."""

    width: int = 640
    height: int = 480
    fx: float = 525.0
    fy: float = 525.0
    cx: float = 319.5
    cy: float = 239.5

    @property
    def fov_y_deg(self) -> float:
        """Vertical field of view, what pybullet's projection takes."""
        return math.degrees(2 * math.atan(self.height / (2 * self.fy)))


@dataclass(frozen=True)
class DepthNoise:
    """Kinect v1 depth errors: axial noise σ(z) = k z² (Khoshelham & Elberink 2012,
    k = 1.425e-3 1/m), 1 mm quantisation, holes along depth edges and random dropouts."""

    axial_k_per_m: float = 1.425e-3
    quantum_m: float = 0.001
    edge_jump_m: float = 0.01  # a depth step above this is an edge ...
    edge_hole_prob: float = 0.6  # ... whose pixels go missing with this probability
    dropout_prob: float = 0.003
    min_range_m: float = 0.4
    max_range_m: float = 4.0


@dataclass
class RGBDFrame:
    """One rendered view: ``rgb`` (H, W, 3) uint8, ``depth_m`` (H, W) float32 (NaN = hole),
    ``depth_clean_m`` without noise, ``segmentation`` (H, W) int32 body ids (-1 = nothing)."""

    rgb: np.ndarray
    depth_m: np.ndarray
    depth_clean_m: np.ndarray
    segmentation: np.ndarray


@dataclass
class CleanRender:
    """A render before the depth noise: ``rgb`` (H, W, 3) uint8, ``depth_m`` (H, W) float64,
    ``segmentation`` (H, W) int32 body ids (-1 = nothing)."""

    rgb: np.ndarray
    depth_m: np.ndarray
    segmentation: np.ndarray

    def with_noise(self, rng: np.random.Generator,
                   noise: DepthNoise | None = None) -> RGBDFrame:
        """The frame with Kinect-like depth noise drawn from ``rng`` (:func:`add_depth_noise`)."""
        noisy = add_depth_noise(self.depth_m, rng, noise or DepthNoise())
        return RGBDFrame(rgb=self.rgb, depth_m=noisy,
                         depth_clean_m=self.depth_m.astype(np.float32),
                         segmentation=self.segmentation)


class TopDownCamera:
    """A camera at ``height_m`` above the world origin looking straight down.

    Image +x is world +x and image +y is world −y, so a grasp angle in the image is the
    negated yaw in the world (see :meth:`pixel_to_world`).
    """

    def __init__(self, height_m: float = 0.9, intrinsics: CameraIntrinsics | None = None,
                 near_m: float = 0.1, far_m: float = 3.0) -> None:
        self.height_m, self.near_m, self.far_m = height_m, near_m, far_m
        self.k = intrinsics or CameraIntrinsics()
        self.view = pb.computeViewMatrix([0, 0, height_m], [0, 0, 0], [0, 1, 0])
        self.proj = pb.computeProjectionMatrixFOV(self.k.fov_y_deg, self.k.width / self.k.height,
                                                  near_m, far_m)

    def render(self, client: int, rng: np.random.Generator, noise: DepthNoise | None = None,
               light_direction: tuple[float, float, float] = (0.3, 0.3, 1.0),
               light_color: tuple[float, float, float] = (1.0, 1.0, 1.0),
               ambient: float = 0.6, diffuse: float = 0.4) -> RGBDFrame:
        """Render with the CPU TinyRenderer and add Kinect-like depth noise."""
        return self.render_clean(client, light_direction, light_color, ambient,
                                 diffuse).with_noise(rng, noise)

    def render_clean(self, client: int,
                     light_direction: tuple[float, float, float] = (0.3, 0.3, 1.0),
                     light_color: tuple[float, float, float] = (1.0, 1.0, 1.0),
                     ambient: float = 0.6, diffuse: float = 0.4) -> CleanRender:
        """Render with the CPU TinyRenderer, without noise: what a caller can check (the
        segmentation, say) before it draws the noise with :meth:`CleanRender.with_noise`."""
        _, _, rgba, zbuf, seg = pb.getCameraImage(
            self.k.width, self.k.height, self.view, self.proj, lightDirection=light_direction,
            lightColor=light_color, lightAmbientCoeff=ambient, lightDiffuseCoeff=diffuse,
            shadow=1, renderer=pb.ER_TINY_RENDERER, physicsClientId=client)
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(self.k.height, self.k.width, 4)[..., :3]
        zbuf = np.asarray(zbuf, dtype=np.float64).reshape(self.k.height, self.k.width)
        depth = self.far_m * self.near_m / (self.far_m - (self.far_m - self.near_m) * zbuf)
        seg = np.asarray(seg, dtype=np.int64).reshape(self.k.height, self.k.width)
        seg = np.where(seg < 0, -1, seg & ((1 << 24) - 1)).astype(np.int32)  # body id bits
        return CleanRender(rgb=rgb.copy(), depth_m=depth, segmentation=seg)

    def pixel_to_world(self, u: float, v: float, depth_m: float) -> np.ndarray:
        """Back-project a pixel and its depth to world coordinates (metres)."""
        x = (u - self.k.cx) * depth_m / self.k.fx
        y = (v - self.k.cy) * depth_m / self.k.fy
        return np.array([x, -y, self.height_m - depth_m])

    def metres_to_pixels(self, length_m: float, depth_m: float) -> float:
        """A length at ``depth_m`` from the camera, in pixels."""
        return length_m * self.k.fx / depth_m


def add_depth_noise(depth_m: np.ndarray, rng: np.random.Generator,
                    noise: DepthNoise) -> np.ndarray:
    """Kinect-like noisy depth (float32 metres, NaN for holes) from a clean depth map."""
    d = rng.normal(0.0, 1.0, depth_m.shape)  # in place from here (the same per element)
    d *= noise.axial_k_per_m
    d *= depth_m ** 2
    d += depth_m
    d /= noise.quantum_m
    np.round(d, out=d)
    d *= noise.quantum_m
    jump = np.maximum(np.abs(ndimage.sobel(depth_m, axis=0)),
                      np.abs(ndimage.sobel(depth_m, axis=1)))
    edges = ndimage.binary_dilation(jump > 4 * noise.edge_jump_m)  # sobel gain is 4
    holes = (edges & (rng.random(d.shape) < noise.edge_hole_prob)) | (
        rng.random(d.shape) < noise.dropout_prob)
    holes |= (depth_m < noise.min_range_m) | (depth_m > noise.max_range_m)
    d[holes] = np.nan
    return d.astype(np.float32)
