"""The pybullet generator's tiny dataset is self-consistent, deterministic and atomic."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from oognet.data.consistency import check_consistency
from oognet.data.dataset import GraspDataset
from oognet.data.format import DatasetWriter, GraspDatasetError
from oognet.sim.camera import TopDownCamera
from oognet.sim.generate import PREVIEW_FILE, generate_dataset
from oognet.sim.scene import OBJECT_CLASSES, TableScene
from oognet.sim.texture import TEXTURE_KINDS, TableTexture, random_table_texture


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
    textures = [im["texture"] for im in coco["images"]]  # recorded per image, like the layout
    assert all(t["kind"] in TEXTURE_KINDS for t in textures)
    assert len({json.dumps(t) for t in textures}) == 3
    background = []  # median table colour, away from all objects
    for im in coco["images"]:
        sample = GraspDataset(root).raw(im["id"] - 1)
        table = ~sample["target"]["masks"].any(0)
        background.append(np.median(sample["rgb"][table], axis=0))
    assert min(np.abs(background[i] - background[j]).max()
               for i in range(3) for j in range(i)) > 5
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
    assert second["images"][0]["texture"] == first["images"][0]["texture"]
    np.testing.assert_array_equal(np.asarray(Image.open(root / "rgb/000001.png")),
                                  np.asarray(Image.open(again / "rgb/000001.png")))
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


def _table_pixel(rgb: np.ndarray, x_m: float, y_m: float) -> np.ndarray:
    """The colour where the empty table (0.9 m below the camera) shows world point (x, y)."""
    return rgb[round(239.5 - 525 * y_m / 0.9), round(319.5 + 525 * x_m / 0.9)].astype(int)


def test_table_texture_varies_per_scene_and_is_fixed_by_seed():
    scene, cam = TableScene(), TopDownCamera()

    def render(table: TableTexture) -> np.ndarray:
        scene.reset(table)
        return cam.render(scene.client, np.random.default_rng(0)).rgb

    try:
        seeded = [render(random_table_texture(np.random.default_rng(s))) for s in (1, 2, 1)]
        checker = render(TableTexture("checker", (0.2, 0.2, 0.2), (0.8, 0.8, 0.8), frequency=8))
    finally:
        scene.close()
    # same seed -> the same pixels, even after another texture was loaded in between
    np.testing.assert_array_equal(seeded[0], seeded[2])
    assert np.abs(seeded[0].astype(int) - seeded[1]).mean() > 10
    # the pattern itself is rendered: 8 cells per 2 m tile, i.e. 0.25 m cells, seamless
    # across x = 0 where two tiles meet
    dark_light = np.abs(_table_pixel(checker, 0.125, 0.125) - _table_pixel(checker, 0.375, 0.125))
    assert dark_light.min() > 80
    np.testing.assert_array_equal(_table_pixel(checker, -0.125, 0.125),
                                  _table_pixel(checker, 0.375, 0.125))
    assert checker.reshape(-1, 3).std(0).min() > 40
    # the record stored per image redraws the texture
    wood = random_table_texture(np.random.default_rng(1))  # seed 1: wood, seed 2: noise
    assert wood.kind == "wood"
    again = TableTexture(**json.loads(json.dumps(wood.record())))
    np.testing.assert_array_equal(again.image(), wood.image())


def test_camera_projection_matches_pixel_to_world():
    import pybullet as pb

    scene, cam = TableScene(), TopDownCamera()
    try:
        scene.reset(TableTexture("plain", (0.5, 0.5, 0.5)))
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
