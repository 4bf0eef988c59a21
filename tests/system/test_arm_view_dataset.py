"""Detection frames from the arm's camera (system.grasping.arm_view_dataset): two frames,
one per layout, read back as a grasp dataset; each holds the target's class with the mask
pybullet's segmentation gives it, and the folder is the same for the same seed."""

from __future__ import annotations

import json

import numpy as np
import pytest

from oognet.data.dataset import GraspDataset
from oognet.data.format import decode_mask
from system.grasping.arm_view_dataset import frame_plan, write_arm_view_dataset
from system.grasping.scene import CLASS_NAMES, LAYOUTS
from system.robot.camera import INTRINSICS


def test_frame_plan_covers_every_class_in_both_layouts():
    plans = {frame_plan(i) for i in range(2 * len(CLASS_NAMES))}
    assert plans == {(layout, c) for layout in LAYOUTS for c in CLASS_NAMES}


def test_two_arm_views_read_back_with_their_targets(tmp_path):
    stats = write_arm_view_dataset(tmp_path / "arm", 2, seed=3, progress=False)
    assert stats.images == 2 and stats.objects >= 2
    coco = json.loads((tmp_path / "arm" / "annotations.json").read_text())
    assert [c["name"] for c in coco["categories"]] == list(CLASS_NAMES)
    dataset = GraspDataset(tmp_path / "arm")
    for k, image in enumerate(coco["images"]):
        layout, target = frame_plan(k)
        assert (image["layout"], image["target_class"]) == (layout, target)
        assert (image["height"], image["width"]) == (INTRINSICS.height, INTRINSICS.width)
        anns = [a for a in coco["annotations"] if a["image_id"] == image["id"]]
        classes = [CLASS_NAMES[a["category_id"] - 1] for a in anns]
        assert target in classes and (len(classes) == 1) == (layout == "single")
        masks = [decode_mask(a["segmentation"]) for a in anns]
        assert not np.any(np.sum(masks, axis=0) > 1)  # visible masks do not overlap
        assert all(a["grasps"] == [] for a in anns)
        sample = dataset[k]
        assert tuple(sample["rgb"].shape[-2:]) == (INTRINSICS.height, INTRINSICS.width)
        assert len(sample["target"]["labels"]) == len(anns)
    again = write_arm_view_dataset(tmp_path / "again", 2, seed=3, progress=False)
    assert again.objects == stats.objects
    assert json.loads((tmp_path / "again" / "annotations.json").read_text())["annotations"] \
        == coco["annotations"]
    with pytest.raises(ValueError, match="n_images"):
        write_arm_view_dataset(tmp_path / "none", 0)
