"""Table-top scenes of 3-5 objects dropped and settled by pybullet physics (thesis 4.6.1)."""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as pb
import pybullet_data
from PIL import Image

from oognet.sim.texture import TableTexture


@dataclass(frozen=True)
class ObjectClass:
    """One of the 17 classes: a pybullet_data URDF, a scale and one colour for all instances
    (instances of a class look alike, 4.6.1)."""

    name: str
    urdf: str  # relative to pybullet_data.getDataPath()
    scale: float
    rgba: tuple[float, float, float, float]


OBJECT_CLASSES: tuple[ObjectClass, ...] = (
    ObjectClass("mug", "objects/mug.urdf", 0.7, (0.85, 0.85, 0.80, 1)),
    ObjectClass("duck", "duck_vhacd.urdf", 0.9, (0.95, 0.80, 0.10, 1)),
    ObjectClass("teddy", "teddy_vhacd.urdf", 0.8, (0.55, 0.35, 0.20, 1)),
    ObjectClass("cube", "cube_small.urdf", 1.0, (0.80, 0.15, 0.15, 1)),
    ObjectClass("ball", "sphere_small.urdf", 0.8, (0.15, 0.55, 0.85, 1)),
    ObjectClass("lego", "lego/lego.urdf", 2.0, (0.10, 0.70, 0.25, 1)),
    ObjectClass("jenga_block", "jenga/jenga.urdf", 1.0, (0.90, 0.70, 0.45, 1)),
    ObjectClass("domino", "domino/domino.urdf", 1.5, (0.20, 0.20, 0.25, 1)),
    *(ObjectClass(f"blob_{i:03d}", f"random_urdfs/{i:03d}/{i:03d}.urdf", 0.7, rgba)
      for i, rgba in enumerate([(0.6, 0.2, 0.7, 1), (0.9, 0.5, 0.1, 1), (0.3, 0.8, 0.8, 1),
                                (0.7, 0.7, 0.2, 1), (0.9, 0.4, 0.6, 1), (0.4, 0.4, 0.9, 1),
                                (0.5, 0.9, 0.4, 1), (0.8, 0.3, 0.3, 1), (0.3, 0.5, 0.3, 1)])),
)
assert len(OBJECT_CLASSES) == 17  # 4.6.1: 17 classes

WORKSPACE_HALF_M = (0.22, 0.16)  # x, y half-extent of the drop area on the table


@dataclass
class PlacedObject:
    """A settled object: pybullet body id and its class index (0-based)."""

    body_id: int
    class_index: int


class TableScene:
    """A headless pybullet world with a table plane; objects are dropped and left to settle."""

    def __init__(self, texture_dir: str | os.PathLike[str] | None = None) -> None:
        """``texture_dir``: where the table's tiles pass through on their way to pybullet (a
        temporary folder made inside it, removed by :meth:`close`; default the system's)."""
        self.client = pb.connect(pb.DIRECT)
        pb.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=self.client)
        self.table_id = -1
        self._texture_dir = tempfile.TemporaryDirectory(prefix="oognet_table_", dir=texture_dir)
        self._textures_loaded = 0

    def close(self) -> None:
        pb.disconnect(self.client)
        self._texture_dir.cleanup()

    def reset(self, table: TableTexture | None = None) -> None:
        """Empty the world, leaving a table with the given texture (the image background).

        ``None`` leaves the table untextured until :meth:`set_table_texture`: the texture
        only matters to the camera, so a scene that physics rejects need not pay for it.
        """
        pb.resetSimulation(physicsClientId=self.client)
        pb.setGravity(0, 0, -9.81, physicsClientId=self.client)
        self.table_id = pb.loadURDF("plane.urdf", physicsClientId=self.client)
        if table is not None:
            self.set_table_texture(table)

    def set_table_texture(self, table: TableTexture) -> None:
        """Paint the table with ``table``'s tile (visual only: physics is not touched)."""
        # pybullet caches textures by file name, so every texture gets a new one
        self._textures_loaded += 1
        path = Path(self._texture_dir.name) / f"table_{self._textures_loaded}.bmp"
        Image.fromarray(table.image()).save(path)  # BMP: ~10x faster to write and read than PNG
        texture_id = pb.loadTexture(str(path), physicsClientId=self.client)
        path.unlink()  # pybullet holds the pixels now
        # white, because the renderer multiplies the texture by the colour
        pb.changeVisualShape(self.table_id, -1, rgbaColor=(1, 1, 1, 1),
                             textureUniqueId=texture_id, physicsClientId=self.client)

    def drop(self, class_indices: list[int], overlapping: bool,
             rng: np.random.Generator) -> list[PlacedObject]:
        """Drop objects from above and settle them.

        ``overlapping``: spawned in a tight cluster at staggered heights, so they land on and
        against each other; otherwise spread out with at least 0.13 m between spawn points.
        """
        spawn = _spawn_points(len(class_indices), overlapping, rng)
        placed = []
        for k, (c, xy) in enumerate(zip(class_indices, spawn, strict=True)):
            cls = OBJECT_CLASSES[c]
            z = 0.05 + (0.05 * k if overlapping else 0.0)
            orn = pb.getQuaternionFromEuler(rng.uniform(-math.pi, math.pi, 3).tolist())
            body = pb.loadURDF(cls.urdf, [float(xy[0]), float(xy[1]), z], orn,
                               globalScaling=cls.scale, physicsClientId=self.client)
            pb.changeVisualShape(body, -1, rgbaColor=cls.rgba, physicsClientId=self.client)
            placed.append(PlacedObject(body, c))
        self.settle([p.body_id for p in placed])
        return placed

    def settle(self, bodies: list[int], max_steps: int = 720) -> None:
        """Step physics (240 Hz) until every body is nearly at rest or ``max_steps`` pass."""
        for step in range(max_steps):
            pb.stepSimulation(physicsClientId=self.client)
            if step % 20 == 19 and all(
                    np.linalg.norm(pb.getBaseVelocity(b, physicsClientId=self.client)[0]) < 2e-3
                    for b in bodies):
                return

    def in_contact(self, a: int, b: int) -> bool:
        """Whether two bodies touch (an overlap in the top-down view follows from stacking)."""
        return bool(pb.getContactPoints(a, b, physicsClientId=self.client))


def _spawn_points(n: int, overlapping: bool, rng: np.random.Generator) -> np.ndarray:
    """``(n, 2)`` spawn positions in metres inside the workspace."""
    half = np.array(WORKSPACE_HALF_M)
    if overlapping:
        centre = rng.uniform(-0.5, 0.5, 2) * half
        return centre + rng.normal(0.0, 0.015, (n, 2))
    points: list[np.ndarray] = []
    while len(points) < n:  # rejection sampling; the area fits 5 easily
        p = rng.uniform(-1, 1, 2) * half
        if all(np.linalg.norm(p - q) >= 0.13 for q in points):
            points.append(p)
    return np.array(points)
