"""Render the multi-object grasp dataset (thesis 4.6.1) with pybullet.

Per image: 3-5 objects of different classes, dropped onto the table and settled; the layout
alternates between overlapping (even image index) and separate (odd), and the recorded
``layout`` is what physics produced (``overlapping`` iff two objects touch); ``texture`` records
the table's look (:class:`~oognet.sim.texture.TableTexture` fields). A scene is redrawn
(up to ``MAX_ATTEMPTS``) if its layout came out wrong, an object is nearly hidden
(< ``MIN_VISIBLE_PX``) or has no good grasp. Everything is drawn from
``numpy.random.default_rng((seed, image_index, attempt))``, so a seed fixes the dataset, and
the scenes can be rendered by several worker processes (one pybullet world each) in any order:
the dataset does not depend on how many there are.
"""

from __future__ import annotations

import multiprocessing
import os
import tempfile
import time
from collections.abc import Iterator
from contextlib import closing
from dataclasses import dataclass
from functools import partial
from itertools import combinations
from multiprocessing import util as mp_util
from pathlib import Path
from typing import Any

import numpy as np

from bcirun.progress import progress_bar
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
    """What :func:`generate_dataset` wrote and how long it took (``workers`` processes)."""

    images: int
    objects: int
    grasps: int
    overlapping_images: int
    attempts: int
    seconds: float
    workers: int = 1

    @property
    def scenes_per_s(self) -> float:
        return self.images / self.seconds


def _render_scene(scene: TableScene, camera: TopDownCamera, rng: np.random.Generator,
                  want_overlap: bool, gripper: ParallelGripper) -> dict | None:
    """One attempt at a scene: the image, noisy depth and (category id, mask, grasps) per
    object, or ``None`` if it does not meet the requirements.

    Work waits for the checks that can reject the attempt before it: the table's tile is
    made only for a layout physics accepted, the depth noise drawn only once every object is
    visible enough. A rejected attempt's draws are thrown away, so this changes no scene.
    """
    counts = list(OBJECT_COUNT_PROBS)
    n = int(rng.choice(counts, p=list(OBJECT_COUNT_PROBS.values())))
    classes = rng.choice(len(OBJECT_CLASSES), size=n, replace=False).tolist()
    table = random_table_texture(rng)  # background colour and texture vary (4.6.1)
    scene.reset()  # the table is painted once physics has accepted the layout
    placed = scene.drop(classes, want_overlap, rng)
    touching = any(scene.in_contact(a.body_id, b.body_id) for a, b in combinations(placed, 2))
    if touching != want_overlap:
        return None
    scene.set_table_texture(table)
    view = camera.render_clean(scene.client,
                               light_direction=tuple(rng.uniform([-1, -1, 0.5], [1, 1, 1.5])),
                               light_color=tuple(rng.uniform(0.8, 1.0, 3)),
                               ambient=float(rng.uniform(0.4, 0.7)),
                               diffuse=float(rng.uniform(0.3, 0.6)))
    masks = [view.segmentation == p.body_id for p in placed]
    if any(m.sum() < MIN_VISIBLE_PX for m in masks):
        return None
    frame = view.with_noise(rng)
    any_object = np.logical_or.reduce(masks)
    objects = []
    for p, mask in zip(placed, masks, strict=True):
        grasps = antipodal_grasps(mask, any_object & ~mask, frame.depth_clean_m,
                                  camera.k.fx, rng, gripper)
        if len(grasps) == 0:
            return None
        objects.append((p.class_index + 1, mask, grasps))
    return {"rgb": frame.rgb, "depth_m": frame.depth_m, "objects": objects,  # what is written
            "texture": table.record(), "layout": "overlapping" if touching else "separate"}


def _make_scene(scene: TableScene, camera: TopDownCamera, gripper: ParallelGripper, seed: int,
                index: int) -> tuple[dict, int]:
    """Image ``index``'s accepted scene and the attempts it took (its draws depend on
    ``(seed, index, attempt)`` only, not on the scenes this world rendered before)."""
    for attempt in range(MAX_ATTEMPTS):
        rng = np.random.default_rng((seed, index, attempt))
        got = _render_scene(scene, camera, rng, want_overlap=index % 2 == 0, gripper=gripper)
        if got is not None:
            return got, attempt + 1
    raise RuntimeError(f"image {index}: no acceptable scene in {MAX_ATTEMPTS} tries")


_worker: dict[str, Any] = {}  # a worker process's world, camera and gripper


def _init_worker(camera: TopDownCamera, gripper: ParallelGripper, texture_dir: str) -> None:
    """Open the worker's pybullet world; it is closed when the worker exits normally (and its
    texture folder inside ``texture_dir`` goes with that when the pool is terminated)."""
    scene = TableScene(texture_dir)
    mp_util.Finalize(None, scene.close, exitpriority=10)
    _worker.update(scene=scene, camera=camera, gripper=gripper)


def _worker_scene(seed: int, index: int) -> tuple[dict, int]:
    return _make_scene(_worker["scene"], _worker["camera"], _worker["gripper"], seed, index)


def _scenes(n_images: int, seed: int, camera: TopDownCamera, gripper: ParallelGripper,
            workers: int) -> Iterator[tuple[dict, int]]:
    """Scenes ``0 .. n_images - 1`` in order, rendered here or by ``workers`` processes."""
    if workers == 1:
        scene = TableScene()
        try:
            for i in range(n_images):
                yield _make_scene(scene, camera, gripper, seed, i)
        finally:
            scene.close()
        return
    methods = multiprocessing.get_all_start_methods()  # fork: no re-import in the workers
    ctx = multiprocessing.get_context("fork" if "fork" in methods else None)
    with (tempfile.TemporaryDirectory(prefix="oognet_tables_") as texture_dir,
          ctx.Pool(workers, initializer=_init_worker,
                   initargs=(camera, gripper, texture_dir)) as pool):  # the pool ends first
        yield from pool.imap(partial(_worker_scene, seed), range(n_images))
        pool.close()  # normal exit, so each worker closes its world
        pool.join()


def _available_cpus() -> int:
    """CPUs this process may run on (its affinity mask where the OS has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # no affinity masks (macOS, Windows)
        return os.cpu_count() or 1


def generate_dataset(out: str | os.PathLike[str], n_images: int = THESIS_N_IMAGES, seed: int = 0,
                     overwrite: bool = False, progress: bool = True,
                     n_preview: int = 4, workers: int | None = None) -> GenerationStats:
    """Write a dataset folder atomically and a preview picture of annotated scenes in it.

    Parameters
    ----------
    out : path
        The dataset folder (written into a hidden sibling, renamed into place at the end).
    n_images, seed : int
        How many scenes, and the seed that fixes all of them.
    overwrite : bool
        Replace an existing ``out``.
    progress : bool
        Show a progress bar.
    n_preview : int
        Scenes drawn into ``preview.png`` (0: no preview).
    workers : int or None
        Processes that render scenes (one pybullet world each); ``None``: one per available
        CPU (one in a daemon process), at most ``n_images``; 1: in this process. The dataset
        is the same for any value.

    Returns
    -------
    GenerationStats
        Counts of what was written, attempts, wall time and workers.
    """
    if workers is not None and workers < 1:
        raise ValueError(f"workers must be >= 1 or None, got {workers}")
    out = Path(out)
    if workers is None:  # a daemon (a pool's worker, say) may not start processes itself
        workers = 1 if multiprocessing.current_process().daemon else _available_cpus()
    workers = max(1, min(workers, n_images))
    camera, gripper = TopDownCamera(), ParallelGripper()
    start, attempts = time.perf_counter(), 0
    info = {"generator": "oognet.sim.generate", "seed": seed, "camera": vars(camera.k),
            "camera_height_m": camera.height_m, "gripper": vars(gripper),
            "classes_from": {c.name: c.urdf for c in OBJECT_CLASSES}}
    with DatasetWriter(out, [c.name for c in OBJECT_CLASSES], info=info,
                       overwrite=overwrite) as writer:
        # closing(): on an error the workers end with the writer, not when collected
        with closing(_scenes(n_images, seed, camera, gripper, workers)) as scenes:
            for got, tries in progress_bar(scenes, enabled=progress, total=n_images, desc="scenes"):
                attempts += tries
                image_id = writer.add_image(got["rgb"], got["depth_m"],
                                            layout=got["layout"], texture=got["texture"])
                for category_id, mask, grasps in got["objects"]:
                    writer.add_object(image_id, category_id, mask, grasps)
        if n_preview > 0:
            writer.flush()
            assert writer.tmp is not None
            write_preview(writer.tmp, writer.tmp / PREVIEW_FILE, n_preview)
    coco = load_annotations(out)
    return GenerationStats(
        images=len(coco["images"]), objects=len(coco["annotations"]),
        grasps=sum(len(a["grasps"]) for a in coco["annotations"]),
        overlapping_images=sum(im["layout"] == "overlapping" for im in coco["images"]),
        attempts=attempts, seconds=time.perf_counter() - start, workers=workers)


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
