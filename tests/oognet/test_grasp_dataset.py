"""Dataset format, loader (4.6.2), validation errors and the 4:1 datamodule split (4.6.3)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from oognet.data.augment import AugmentConfig
from oognet.data.datamodule import GraspDataModule, split_image_ids
from oognet.data.dataset import GraspDataset, depth_to_3channel
from oognet.data.format import DatasetWriter, GraspDatasetError, encode_mask, load_annotations

H, W = 48, 64


def write_toy(root: Path, n_images: int = 5) -> Path:
    """n images, each with two rectangular objects; object 1 has two grasps, object 2 one."""
    with DatasetWriter(root, ["box", "bar"]) as w:
        for i in range(n_images):
            rgb = np.full((H, W, 3), 10 * i, np.uint8)
            depth = np.full((H, W), 0.8, np.float32)
            depth[0, :4] = np.nan
            depth[10:20, 5:25] = 0.7
            image_id = w.add_image(rgb, depth, layout="separate")
            m1 = np.zeros((H, W), bool)
            m1[10:20, 5:25] = True
            m2 = np.zeros((H, W), bool)
            m2[30:40, 40:44] = True
            w.add_object(image_id, 1, m1, np.array([[15, 15, 12, 4, math.radians(90)],
                                                    [10, 15, 12, 4, math.radians(-30)]]))
            w.add_object(image_id, 2, m2, np.array([[42, 35, 8, 3, 0.0]]))
    return root


def test_depth_to_3channel_follows_4_6_2():
    d = np.array([[np.nan, 0.5], [1.0, 0.25]], np.float32)
    out = depth_to_3channel(d)
    assert out.shape == (2, 2, 3) and out.dtype == np.uint8
    np.testing.assert_array_equal(out[..., 0], [[0, 128], [255, 64]])  # NaN -> 0, max -> 255
    assert (out[..., 0] == out[..., 1]).all() and (out[..., 1] == out[..., 2]).all()


def test_dataset_returns_detection_targets(tmp_path):
    ds = GraspDataset(write_toy(tmp_path / "toy"))
    assert len(ds) == 5
    s = ds[0]
    assert s["rgb"].shape == (3, H, W) and s["depth3"].shape == (3, H, W)
    assert s["depth3"][:, 0, :4].eq(0).all()  # the NaN hole is 0
    assert s["depth3"].max() == 255
    assert s["depth_m"][0, 0] == 0 and abs(float(s["depth_m"][5, 5]) - 0.8) < 1e-6
    t = s["target"]
    assert t["boxes"].tolist() == [[5, 10, 25, 20], [40, 30, 44, 40]]  # x1y1x2y2 = mask extent
    assert t["labels"].tolist() == [1, 2]
    assert t["masks"].shape == (2, H, W) and int(t["masks"][0].sum()) == 200
    assert t["grasp_object"].tolist() == [0, 0, 1]
    np.testing.assert_allclose(t["grasps"][:, 4].numpy(), [math.pi / 2, -math.pi / 6, 0],
                               atol=1e-6)
    # target() gives the same target from the annotations alone, for every image
    for i in range(len(ds)):
        from_images, from_annotations = ds.raw(i)["target"], ds.target(i)
        assert from_images.keys() == from_annotations.keys()
        for key, value in from_images.items():
            np.testing.assert_array_equal(from_annotations[key], value, err_msg=key)


def _corrupt(root: Path, edit) -> None:
    path = root / "annotations.json"
    coco = json.loads(path.read_text())
    edit(coco)
    path.write_text(json.dumps(coco))


@pytest.mark.parametrize(("edit", "message"), [
    (lambda c: c["annotations"][2]["grasps"][0].__setitem__(2, 0.0), "annotation 3: grasp 0"),
    (lambda c: c["annotations"][3]["grasps"][0].__setitem__(3, -1.0), "annotation 4: grasp 0"),
    (lambda c: c["annotations"][1].__setitem__("bbox", [40, 30, 30, 10]), "annotation 2: box"),
    (lambda c: c["annotations"][0].__setitem__("image_id", 99), "annotation 1: object on unknown"),
    (lambda c: c["annotations"][0].__setitem__("bbox", [5, 10, 0, 10]), "annotation 1: box has"),
])
def test_malformed_annotations_are_reported(tmp_path, edit, message):
    root = write_toy(tmp_path / "toy")
    _corrupt(root, edit)
    with pytest.raises(GraspDatasetError, match=message) as err:
        GraspDataset(root)
    assert "annotations.json" in str(err.value)


def test_missing_image_file_is_reported(tmp_path):
    root = write_toy(tmp_path / "toy")
    (root / "rgb" / "000002.png").unlink()
    with pytest.raises(GraspDatasetError, match=r"image 2: missing file .*000002\.png"):
        load_annotations(root)


def test_empty_mask_grasps_have_no_object(tmp_path):
    root = tmp_path / "bad"
    with pytest.raises(GraspDatasetError, match="annotation 1: empty mask"), \
            DatasetWriter(root, ["box"]) as w:
        i = w.add_image(np.zeros((H, W, 3), np.uint8))
        w.coco["annotations"].append({"id": 1, "image_id": i, "category_id": 1,
                                      "bbox": [1, 1, 2, 2], "iscrowd": 0, "area": 0,
                                      "segmentation": encode_mask(np.zeros((H, W), bool)),
                                      "grasps": [[2, 2, 2, 2, 0]]})
    assert not root.exists()


def test_writer_is_atomic(tmp_path):
    root = tmp_path / "ds"
    with pytest.raises(KeyboardInterrupt), DatasetWriter(root, ["box"]) as w:
        w.add_image(np.zeros((H, W, 3), np.uint8))
        raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []  # neither the dataset nor its temp folder
    write_toy(root, 1)
    with pytest.raises(FileExistsError):
        write_toy(root, 1)


def test_split_is_4_to_1_and_fixed_by_seed():
    ids = list(range(1, 101))
    train, test = split_image_ids(ids, seed=3)
    assert len(train) == 80 and len(test) == 20
    assert sorted(train + test) == ids
    assert split_image_ids(ids, seed=3) == (train, test)
    assert split_image_ids(ids, seed=4)[1] != test


def test_datamodule_loaders(tmp_path):
    dm = GraspDataModule(write_toy(tmp_path / "toy", 10), batch_size=4, seed=0)
    dm.setup("fit")
    assert len(dm.train_set) == 8 and len(dm.test_set) == 2
    assert not set(dm.train_set.image_ids) & set(dm.test_set.image_ids)
    batch = next(iter(dm.train_dataloader()))
    assert len(batch) == 4 and batch[0]["rgb"].shape == (3, H, W)


def test_datamodule_augments_only_training_images(tmp_path):
    dm = GraspDataModule(write_toy(tmp_path / "toy", 10), batch_size=2, seed=0,
                         augment=AugmentConfig(rotation_deg=90, translation_frac=0.0))
    dm.setup("fit")
    raw = dm.train_set.raw(0)
    torch.manual_seed(0)
    s = dm.train_set[0]
    assert s["rgb"].dtype == torch.uint8 and s["target"]["grasps"].shape[1] == 5
    assert not np.allclose(s["target"]["grasps"].numpy(), raw["target"]["grasps"])
    np.testing.assert_array_equal(dm.test_set[0]["target"]["grasps"].numpy(),
                                  dm.test_set.raw(0)["target"]["grasps"])
