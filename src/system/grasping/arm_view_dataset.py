"""Detection frames from the arm's own camera: the selection view of a Table 4.5 trial
(thesis 4.3.2), with every visible object's mask and class, in the grasp dataset's format
(:mod:`oognet.data.format`), so that the object detector can be trained or fine-tuned on
the view it is used on.

The generator's top-down camera (:mod:`oognet.sim.generate`) sees the table from 0.9 m
straight above; the arm's camera looks at the target from the robot's side, tilted, with
the robot's body and the table's edge in the picture. A detector trained on the first alone
misses objects in the second (``docs/results/table_4_5.md``).

Each frame is made exactly as a trial's selection view (:mod:`system.grasping.trial`): a
layout of :func:`~system.grasping.scene.generated_scene` (single or multi-overlapping, the
target class cycling through the generator's classes), the camera panned and tilted onto the
target (:func:`~system.grasping.poses.aim_camera`) at the trial's speed, one rendered frame.
Scenes are drawn with the key ``(ARM_VIEW_KEY, i)``: two numbers, where Table 4.5's keys
have three, so no frame shows a layout of Table 4.5 at any seed. Objects with fewer than the
generator's ``MIN_VISIBLE_PX`` pixels are not annotated, as in the generator (the masks and
classes are :class:`~system.grasping.perception.SimulatorTruth`'s). The frames
carry no grasp rectangles (the view is for detection; grasps are predicted in the look-down
view).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass

import numpy as np

from bcirun.progress import progress_bar
from oognet.data.format import DatasetWriter
from system.grasping.perception import SimulatorTruth
from system.grasping.poses import aim_camera
from system.grasping.scene import CLASS_NAMES, LAYOUTS, generated_scene
from system.grasping.settings import TrialSettings

ARM_VIEW_KEY = 4_030_201  # first element of every frame's scene key (see module docstring)
NO_GRASPS = np.zeros((0, 5))


@dataclass(frozen=True)
class ArmViewStats:
    """What :func:`write_arm_view_dataset` wrote: images, annotated objects, wall time (s)."""

    images: int
    objects: int
    seconds: float


def frame_plan(i: int) -> tuple[str, str]:
    """Frame ``i``'s layout and target class: layouts alternate, classes cycle every two
    frames, so 34 frames hold every class in both layouts."""
    return LAYOUTS[i % len(LAYOUTS)], CLASS_NAMES[(i // len(LAYOUTS)) % len(CLASS_NAMES)]


def write_arm_view_dataset(out: str | os.PathLike[str], n_images: int, seed: int = 0,
                           overwrite: bool = False, progress: bool = True) -> ArmViewStats:
    """Render ``n_images`` selection views and write them as a detection dataset.

    Parameters
    ----------
    out : path
        The dataset folder, written atomically (:class:`~oognet.data.format.DatasetWriter`).
    n_images : int
        Frames to render (one scene each).
    seed : int
        Fixes every scene and the camera's depth noise.
    overwrite : bool
        Replace an existing ``out``.
    progress : bool
        Show a progress bar when stderr is a terminal.

    Returns
    -------
    ArmViewStats
    """
    if n_images < 1:
        raise ValueError(f"n_images must be >= 1, got {n_images}")
    start, objects = time.perf_counter(), 0
    speed = TrialSettings().speed_fraction
    info = {"generator": "system.grasping.arm_view_dataset", "seed": seed,
            "view": "the arm camera's selection view of a Table 4.5 trial",
            "scene_key": [ARM_VIEW_KEY, "image index"], "grasps": "none (detection only)"}
    with DatasetWriter(out, list(CLASS_NAMES), info=info, overwrite=overwrite) as writer:
        for i in progress_bar(range(n_images), enabled=progress, desc="arm views"):
            layout, target_class = frame_plan(i)
            scene = generated_scene(layout, target_class, seed, (ARM_VIEW_KEY, i))
            try:
                assert scene.robot is not None and scene.target is not None
                target = scene.workcell.world_to_base(scene.position_m(scene.target))
                scene.robot.move_joints(aim_camera(target), speed_fraction=speed)
                frame = scene.robot.camera_frame()
                image_id = writer.add_image(frame.rgb, frame.depth_m, layout=layout,
                                            target_class=target_class)
                for obj in SimulatorTruth()(frame, scene):
                    writer.add_object(image_id, CLASS_NAMES.index(obj.class_name) + 1,
                                      obj.mask, NO_GRASPS)
                    objects += 1
            finally:
                scene.close()
    return ArmViewStats(images=n_images, objects=objects, seconds=time.perf_counter() - start)
