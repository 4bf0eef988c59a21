"""Render the multi-object grasp dataset (thesis 4.6.1) with pybullet.

Per image: 3-5 objects of different classes, dropped onto the table and settled; the layout
alternates between overlapping (even image index) and separate (odd), and the recorded
``layout`` is what physics produced (``overlapping`` iff two objects touch); ``texture`` records
the table's look (:class:`~oognet.sim.texture.TableTexture` fields). A scene is redrawn
(up to ``MAX_ATTEMPTS``) if its layout came out wrong, an object is nearly hidden
(< ``MIN_VISIBLE_PX``) or has no good grasp. Everything is drawn from
``numpy.random.default_rng((seed, image_index, attempt))``, so a seed fixes the dataset.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from itertools import combinations
from pathlib import Path

import numpy as np
from tqdm import tqdm

from oognet.data.format import DatasetWriter, load_annotations
from oognet.data.visualize import save_figure
from oognet.sim.antipodal import ParallelGripper, antipodal_grasps
from oognet.sim.camera import TopDownCamera
from oognet.sim.scene import OBJECT_CLASSES, TableScene
from oognet.sim.texture import random_table_texture

THESIS_N_IMAGES = 784  # 4.6.1
OBJECT_COUNT_PROBS = {3: 0.56, 4: 0.34, 5: 0.10}  # mean 3.54 -> ~2,774 objects in 784 images
MAX_ATTEMPTS = 200
MIN_VISIBLE_PX = 150
PREVIEW_FILE = "preview.png"


@dataclass
class GenerationStats:
    images: int
    objects: int
    grasps: int
    overlapping_images: int
    attempts: int
    seconds: float

    @property
    def scenes_per_s(self) -> float:
        return self.images / self.seconds


def _render_scene(scene: TableScene, camera: TopDownCamera, rng: np.random.Generator,
                  want_overlap: bool, gripper: ParallelGripper) -> dict | None:
    """One attempt at a scene; ``None`` if it does not meet the requirements."""
    counts = list(OBJECT_COUNT_PROBS)
    n = int(rng.choice(counts, p=list(OBJECT_COUNT_PROBS.values())))
    classes = rng.choice(len(OBJECT_CLASSES), size=n, replace=False).tolist()
    table = random_table_texture(rng)  # background colour and texture vary (4.6.1)
    scene.reset(table)
    placed = scene.drop(classes, want_overlap, rng)
    touching = any(scene.in_contact(a.body_id, b.body_id) for a, b in combinations(placed, 2))
    if touching != want_overlap:
        return None
    frame = camera.render(scene.client, rng,
                          light_direction=tuple(rng.uniform([-1, -1, 0.5], [1, 1, 1.5])),
                          light_color=tuple(rng.uniform(0.8, 1.0, 3)),
                          ambient=float(rng.uniform(0.4, 0.7)),
                          diffuse=float(rng.uniform(0.3, 0.6)))
    bodies = {p.body_id for p in placed}
    any_object = np.isin(frame.segmentation, list(bodies))
    objects = []
    for p in placed:
        mask = frame.segmentation == p.body_id
        if mask.sum() < MIN_VISIBLE_PX:
            return None
        grasps = antipodal_grasps(mask, any_object & ~mask, frame.depth_clean_m,
                                  camera.k.fx, rng, gripper)
        if len(grasps) == 0:
            return None
        objects.append((p.class_index + 1, mask, grasps))
    return {"frame": frame, "objects": objects, "texture": table.record(),
            "layout": "overlapping" if touching else "separate"}


def generate_dataset(out: str | os.PathLike[str], n_images: int = THESIS_N_IMAGES, seed: int = 0,
                     overwrite: bool = False, progress: bool = True,
                     n_preview: int = 4) -> GenerationStats:
    """Write a dataset folder atomically and a preview picture of annotated scenes in it."""
    out = Path(out)
    camera, gripper, scene = TopDownCamera(), ParallelGripper(), TableScene()
    start, attempts = time.perf_counter(), 0
    info = {"generator": "oognet.sim.generate", "seed": seed, "camera": vars(camera.k),
            "camera_height_m": camera.height_m, "gripper": vars(gripper),
            "classes_from": {c.name: c.urdf for c in OBJECT_CLASSES}}
    try:
        with DatasetWriter(out, [c.name for c in OBJECT_CLASSES], info=info,
                           overwrite=overwrite) as writer:
            for i in tqdm(range(n_images), desc="scenes", disable=not progress):
                for attempt in range(MAX_ATTEMPTS):
                    attempts += 1
                    rng = np.random.default_rng((seed, i, attempt))
                    got = _render_scene(scene, camera, rng, want_overlap=i % 2 == 0,
                                        gripper=gripper)
                    if got is not None:
                        break
                else:
                    raise RuntimeError(f"image {i}: no acceptable scene in {MAX_ATTEMPTS} tries")
                image_id = writer.add_image(got["frame"].rgb, got["frame"].depth_m,
                                            layout=got["layout"], texture=got["texture"])
                for category_id, mask, grasps in got["objects"]:
                    writer.add_object(image_id, category_id, mask, grasps)
            if n_preview > 0:
                writer.flush()
                assert writer.tmp is not None
                write_preview(writer.tmp, writer.tmp / PREVIEW_FILE, n_preview)
    finally:
        scene.close()
    coco = load_annotations(out)
    return GenerationStats(
        images=len(coco["images"]), objects=len(coco["annotations"]),
        grasps=sum(len(a["grasps"]) for a in coco["annotations"]),
        overlapping_images=sum(im["layout"] == "overlapping" for im in coco["images"]),
        attempts=attempts, seconds=time.perf_counter() - start)


def write_preview(root: Path, path: Path, n: int) -> None:
    """Picture of the first ``n`` annotated scenes: masks, boxes, class names and grasps."""
    from oognet.data.dataset import GraspDataset  # the folder must be complete to load it

    ds = GraspDataset(root)
    panels = []
    for k in range(min(n, len(ds))):
        s = ds.raw(k)
        t = s["target"]
        im = ds.image_info(k)
        panels.append({"rgb": s["rgb"], "boxes": t["boxes"], "masks": t["masks"],
                       "labels": [ds.categories[int(c)] for c in t["labels"]],
                       "grasps": t["grasps"], "grasp_object": t["grasp_object"],
                       "title": f"image {s['image_id']} ({im.get('layout', '?')}, "
                                f"{im.get('texture', {}).get('kind', '?')} table)"})
    save_figure(panels, str(path))
