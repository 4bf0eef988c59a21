"""The grasping scene: the generator's table and objects with the IRB 120 beside them, in one
pybullet world (thesis 4.7.3, "Physical Evaluation").

Layouts are made by the grasp data's own scene code (:class:`oognet.sim.scene.TableScene`:
random table texture, objects dropped and settled by physics, 4.6.1):

* ``"single"``: one object of the target class, dropped anywhere in the drop area;
* ``"multi-overlapping"``: 3-5 objects of different classes (the generator's
  :data:`~oognet.sim.generate.OBJECT_COUNT_PROBS`), the target among them, dropped in the
  generator's tight cluster; the layout is kept only if the target touches another object
  (an overlapping layout for the target itself).

A layout is redrawn (up to :data:`MAX_ATTEMPTS`) when an object has left the drop area or
lies where the robot's pedestal goes, or when the generator would have redrawn it (in its
top-down camera an object shows under ``MIN_VISIBLE_PX`` pixels or has no good grasp);
every draw comes from ``numpy.random.default_rng((seed, *key, attempt))``, so a seed and a
trial key fix it.
The robot is added after the objects have settled (a world reset would remove it).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pybullet as pb

from oognet.sim.antipodal import ParallelGripper, antipodal_grasps
from oognet.sim.camera import RGBDFrame, TopDownCamera
from oognet.sim.generate import MIN_VISIBLE_PX, OBJECT_COUNT_PROBS
from oognet.sim.scene import OBJECT_CLASSES, TableScene
from oognet.sim.texture import TableTexture, random_table_texture
from system.grasping.poses import aim_camera
from system.grasping.settings import Workcell
from system.robot.camera import INTRINSICS
from system.robot.pybullet_robot import PybulletRobot

LAYOUTS = ("single", "multi-overlapping")
CLASS_NAMES = tuple(c.name for c in OBJECT_CLASSES)
MAX_ATTEMPTS = 200
AREA_MARGIN_M = 0.03  # an object may have rolled this far out of the drop area
ANNOTATION_DRAWS = 5
SOLVER_ITERATIONS = 200
PLAIN_TABLE = TableTexture("plain", (0.55, 0.55, 0.5))


@dataclass(frozen=True)
class SceneObject:
    """One object on the table: its pybullet body and class name."""

    body_id: int
    class_name: str


class GraspScene:
    """A table (the generator's), objects on it and, once :meth:`start_robot` ran, the robot
    on its pedestal beside it.

    Parameters
    ----------
    workcell : Workcell
        Where the robot stands.
    texture : TableTexture, optional
        The table's look (default plain grey).
    """

    def __init__(self, workcell: Workcell | None = None,
                 texture: TableTexture | None = None) -> None:
        self.workcell = workcell or Workcell()
        self.table = TableScene()
        self.client = self.table.client
        self.table.reset(texture or PLAIN_TABLE)
        self.objects: dict[int, SceneObject] = {}
        self.target: int | None = None
        self.layout = "custom"
        self.robot: PybulletRobot | None = None

    def close(self) -> None:
        """Remove the robot's files and the pybullet world."""
        if self.robot is not None:
            self.robot.close()
        self.table.close()

    # --- building ------------------------------------------------------------------------
    def reset(self, texture: TableTexture) -> None:
        """An empty table with ``texture`` (no robot)."""
        if self.robot is not None:
            self.robot.close()
            self.robot = None
        self.table.reset(texture)
        self.objects, self.target = {}, None

    def add_box(self, size_m: Sequence[float], xy_m: Sequence[float], yaw_rad: float = 0.0,
                mass_kg: float = 0.1, class_name: str = "box",
                rgba: Sequence[float] = (0.8, 0.2, 0.2, 1.0), lateral_friction: float = 0.8
                ) -> int:
        """A box of ``size_m`` (x, y, z) resting on the table at world ``xy_m``, turned by
        ``yaw_rad``; returns its body id."""
        half = [s / 2 for s in size_m]
        col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=self.client)
        vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=list(rgba),
                                   physicsClientId=self.client)
        body = pb.createMultiBody(mass_kg, col, vis, [float(xy_m[0]), float(xy_m[1]), half[2]],
                                  pb.getQuaternionFromEuler([0.0, 0.0, yaw_rad]),
                                  physicsClientId=self.client)
        pb.changeDynamics(body, -1, lateralFriction=lateral_friction,
                          physicsClientId=self.client)
        self.objects[body] = SceneObject(body, class_name)
        return body

    def drop(self, class_names: Sequence[str], overlapping: bool,
             rng: np.random.Generator) -> list[int]:
        """Drop objects of ``class_names`` as the generator does and let them settle."""
        indices = [CLASS_NAMES.index(n) for n in class_names]
        placed = self.table.drop(indices, overlapping, rng)
        for p in placed:
            self.objects[p.body_id] = SceneObject(p.body_id, CLASS_NAMES[p.class_index])
        return [p.body_id for p in placed]

    def start_robot(self, rng: np.random.Generator | None = None) -> PybulletRobot:
        """The pedestal and the robot, its camera aimed at the drop area's centre."""
        wc = self.workcell
        half = [*wc.pedestal_half_m, wc.pedestal_m / 2]
        col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=self.client)
        vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=[0.3, 0.3, 0.35, 1],
                                   physicsClientId=self.client)
        self.pedestal = pb.createMultiBody(0.0, col, vis, [*wc.base_position_m[:2], half[2]],
                                           physicsClientId=self.client)
        # more solver iterations than pybullet's 50, from here on (the layout has settled as
        # the generator settles it): at 50 the 40 N pads squeeze a light, thin object (the
        # 25 g domino) down through the table instead of holding it
        pb.setPhysicsEngineParameter(numSolverIterations=SOLVER_ITERATIONS,
                                     physicsClientId=self.client)
        home = aim_camera(wc.world_to_base(np.zeros(3)))
        self.robot = PybulletRobot(self.client, wc.base_position_m, wc.base_yaw_rad, home,
                                   rng=rng if rng is not None else np.random.default_rng(0))
        return self.robot

    # --- the truth (scoring and simulator-truth mode only) -------------------------------------
    def position_m(self, body: int) -> np.ndarray:
        """A body's position (its base frame origin) in the world."""
        return np.array(pb.getBasePositionAndOrientation(body, physicsClientId=self.client)[0])

    def masks(self, frame: RGBDFrame) -> dict[int, np.ndarray]:
        """Each object's visible pixels ``(H, W)`` in ``frame`` (its segmentation buffer)."""
        return {b: frame.segmentation == b for b in self.objects}

    def annotate(self, frame: RGBDFrame, rng: np.random.Generator,
                 gripper: ParallelGripper | None = None) -> dict[int, np.ndarray]:
        """The grasp rectangles ``(G, 5)`` of each object visible in ``frame`` as the dataset
        annotates them (:func:`oognet.sim.antipodal.antipodal_grasps` on the mask and clean
        depth, 4.6.1); objects under :data:`~oognet.sim.generate.MIN_VISIBLE_PX` pixels get
        none. The annotator samples 80 centres; an object it finds no grasp on is drawn
        again, up to ``ANNOTATION_DRAWS`` times in all (the generator instead redraws the
        whole scene)."""
        masks = self.masks(frame)
        any_object = np.any(np.stack(list(masks.values())), axis=0) if masks else None
        out = {}
        for body, mask in masks.items():
            if mask.sum() < MIN_VISIBLE_PX:
                out[body] = np.zeros((0, 5))
                continue
            for _ in range(ANNOTATION_DRAWS):
                out[body] = antipodal_grasps(mask, any_object & ~mask, frame.depth_clean_m,
                                             INTRINSICS.fx, rng, gripper)
                if len(out[body]):
                    break
        return out


def in_area(position_m: np.ndarray, workcell: Workcell, margin_m: float = AREA_MARGIN_M) -> bool:
    """Whether a world point lies in the drop area (plus ``margin_m``) and off the pedestal."""
    hx, hy = workcell.workspace_half_m
    x, y = float(position_m[0]), float(position_m[1])
    px, py = workcell.base_position_m[:2]
    on_pedestal = (abs(x - px) < workcell.pedestal_half_m[0] + 0.03
                   and abs(y - py) < workcell.pedestal_half_m[1] + 0.03)
    return abs(x) <= hx + margin_m and abs(y) <= hy + margin_m and not on_pedestal


def generator_accepts(scene: GraspScene, bodies: Sequence[int],
                      rng: np.random.Generator) -> bool:
    """The generator's test of a scene (:mod:`oognet.sim.generate`): in its top-down camera
    every object shows at least ``MIN_VISIBLE_PX`` pixels and has a good grasp."""
    frame = TopDownCamera().render(scene.client, rng)
    any_object = np.isin(frame.segmentation, list(bodies))
    for b in bodies:
        mask = frame.segmentation == b
        if mask.sum() < MIN_VISIBLE_PX or len(antipodal_grasps(
                mask, any_object & ~mask, frame.depth_clean_m, TopDownCamera().k.fx, rng)) == 0:
            return False
    return True


def generated_scene(layout: str, target_class: str, seed: int, key: Sequence[int] = (),
                    workcell: Workcell | None = None) -> GraspScene:
    """A layout of :data:`LAYOUTS` with one object of ``target_class`` as the target, drawn
    from ``default_rng((seed, *key, attempt))`` (see the module docstring), robot started."""
    if layout not in LAYOUTS:
        raise ValueError(f"layout must be one of {LAYOUTS}, got {layout!r}")
    if target_class not in CLASS_NAMES:
        raise ValueError(f"target_class must be one of the generator's classes {CLASS_NAMES}, "
                         f"got {target_class!r}")
    scene = GraspScene(workcell)
    counts, probs = list(OBJECT_COUNT_PROBS), list(OBJECT_COUNT_PROBS.values())
    others = [n for n in CLASS_NAMES if n != target_class]
    for attempt in range(MAX_ATTEMPTS):
        rng = np.random.default_rng((seed, *key, attempt))
        scene.reset(random_table_texture(rng))  # background colour and texture vary (4.6.1)
        if layout == "single":
            names = [target_class]
        else:
            n = int(rng.choice(counts, p=probs))
            names = [target_class, *rng.choice(others, size=n - 1, replace=False).tolist()]
            names = [names[i] for i in rng.permutation(n)]  # the target at any height
        bodies = scene.drop(names, overlapping=layout != "single", rng=rng)
        target = bodies[names.index(target_class)]
        if layout != "single" and not any(
                scene.table.in_contact(target, b) for b in bodies if b != target):
            continue
        if all(in_area(scene.position_m(b), scene.workcell) for b in bodies) \
                and generator_accepts(scene, bodies, rng):
            scene.target, scene.layout = target, layout
            scene.start_robot(rng)
            return scene
    scene.close()
    raise RuntimeError(f"no acceptable {layout} layout for {target_class!r} in {MAX_ATTEMPTS} "
                       f"tries (seed {seed}, key {tuple(key)})")


