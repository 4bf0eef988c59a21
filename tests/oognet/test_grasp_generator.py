"""The pybullet generator's tiny dataset is self-consistent, deterministic and atomic."""

from __future__ import annotations

import json

import numpy as np
import pytest

from oognet.data.consistency import check_consistency
from oognet.data.dataset import GraspDataset
from oognet.data.format import DatasetWriter, GraspDatasetError
from oognet.sim.generate import PREVIEW_FILE, generate_dataset
from oognet.sim.scene import OBJECT_CLASSES


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    root = tmp_path_factory.mktemp("gen") / "tiny"
    stats = generate_dataset(root, n_images=3, seed=7, progress=False, n_preview=2)
    return root, stats


@pytest.mark.slow
def test_tiny_dataset_is_consistent(tiny):
    root, stats = tiny
    counts = check_consistency(root)  # centres on masks, boxes = mask extents, grasps owned
    assert counts == {"images": 3, "objects": stats.objects, "grasps": stats.grasps}
    assert 9 <= stats.objects <= 15 and stats.grasps >= stats.objects
    coco = json.loads((root / "annotations.json").read_text())
    assert [im["layout"] for im in coco["images"]] == ["overlapping", "separate", "overlapping"]
    assert len(coco["categories"]) == len(OBJECT_CLASSES) == 17
    assert (root / PREVIEW_FILE).stat().st_size > 10_000
    s = GraspDataset(root)[0]
    assert s["rgb"].shape == (3, 480, 640) and s["depth3"].shape == (3, 480, 640)
    depth = np.load(root / coco["images"][0]["depth_file"])
    assert np.isnan(depth).any() and 0.5 < np.nanmedian(depth) < 1.0  # holes, ~0.9 m away
    for a in coco["annotations"]:  # a class never appears twice in one image (4.6.1)
        same = [b for b in coco["annotations"] if b["image_id"] == a["image_id"]
                and b["category_id"] == a["category_id"]]
        assert len(same) == 1


@pytest.mark.slow
def test_generator_is_deterministic_per_seed(tiny, tmp_path):
    root, _ = tiny
    again = tmp_path / "again"
    generate_dataset(again, n_images=1, seed=7, progress=False, n_preview=1)
    first = json.loads((root / "annotations.json").read_text())
    second = json.loads((again / "annotations.json").read_text())
    assert second["annotations"] == [a for a in first["annotations"] if a["image_id"] == 1]
    np.testing.assert_array_equal(np.load(root / "depth/000001.npy"),
                                  np.load(again / "depth/000001.npy"))


def test_consistency_check_catches_an_off_mask_grasp(tmp_path):
    m = np.zeros((20, 30), bool)
    m[5:10, 5:15] = True
    with DatasetWriter(tmp_path / "d", ["box"]) as w:
        i = w.add_image(np.zeros((20, 30, 3), np.uint8), np.ones((20, 30), np.float32))
        w.add_object(i, 1, m, np.array([[10.0, 7.5, 12, 3, 0.0], [25.0, 15.0, 4, 3, 0.0]]))
    with pytest.raises(GraspDatasetError, match=r"annotation 1: grasp 1 centre \(25.0, 15.0\)"):
        check_consistency(tmp_path / "d")


def test_camera_projection_matches_pixel_to_world():
    import pybullet as pb

    from oognet.sim.camera import TopDownCamera
    from oognet.sim.scene import TableScene

    scene, cam = TableScene(), TopDownCamera()
    try:
        scene.reset((0.5, 0.5, 0.5, 1.0))
        body = pb.loadURDF("cube_small.urdf", [0.10, 0.05, 0.025], physicsClientId=scene.client)
        frame = cam.render(scene.client, np.random.default_rng(0))
    finally:
        scene.close()
    ys, xs = np.nonzero(frame.segmentation == body)
    # top face centre at z = 0.05 m, i.e. 0.85 m from the camera: u = 319.5 + 525 * 0.10 / 0.85
    assert xs.mean() == pytest.approx(319.5 + 525 * 0.10 / 0.85, abs=1.5)
    assert ys.mean() == pytest.approx(239.5 - 525 * 0.05 / 0.85, abs=1.5)  # world +y is up
    u, v = int(round(xs.mean())), int(round(ys.mean()))
    np.testing.assert_allclose(cam.pixel_to_world(u, v, float(frame.depth_clean_m[v, u])),
                               [0.10, 0.05, 0.05], atol=3e-3)
    # perspective extent: the face towards the optical axis shows, so the left edge is the
    # bottom edge x = 0.075 m at 0.9 m, the right edge the top edge x = 0.125 m at 0.85 m
    assert xs.min() == pytest.approx(319.5 + 525 * 0.075 / 0.90, abs=1.5)
    assert xs.max() == pytest.approx(319.5 + 525 * 0.125 / 0.85, abs=1.5)
