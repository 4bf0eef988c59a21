"""Importers, each on tiny files written here in the source's own layout."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PIL import Image

from oognet.data.dataset import GraspDataset
from oognet.data.format import GraspDatasetError
from oognet.data.importers.cornell import import_cornell
from oognet.data.importers.jacquard import import_jacquard
from oognet.data.importers.ocid import import_ocid_grasp
from oognet.data.importers.vmrd import import_vmrd

H, W = 30, 40


def _png(path, array) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(array).save(path)


def _corners(*rects) -> str:
    return "".join(f"{x} {y}\n" for r in rects for x, y in r)


HORIZONTAL = [(10, 10), (30, 10), (30, 16), (10, 16)]  # w 20 along +x, h 6: centre (20, 13)
VERTICAL = [(20, 5), (20, 25), (14, 25), (14, 5)]  # opening along +y: θ = 90° ≡ −90°


def _cornell(root, cpos: str):
    d = root / "01"
    _png(d / "pcd0100r.png", np.zeros((H, W, 3), np.uint8))
    (d / "pcd0100cpos.txt").write_text(cpos)
    (d / "pcd0100cneg.txt").write_text(_corners([(0, 0), (4, 0), (4, 2), (0, 2)]))
    header = "# .PCD v.7\nFIELDS x y z rgb index\nPOINTS 2\nDATA ascii\n"
    (d / "pcd0100.txt").write_text(header + f"1 2 700 0 {13 * W + 20}\n3 4 650.5 0 5\n")


def test_cornell(tmp_path):
    _cornell(tmp_path / "src", _corners(HORIZONTAL, VERTICAL))
    assert import_cornell(tmp_path / "src", tmp_path / "out") == []
    s = GraspDataset(tmp_path / "out").raw(0)
    g = s["target"]["grasps"]
    np.testing.assert_allclose(g, [[20, 13, 20, 6, 0], [17, 15, 20, 6, -math.pi / 2]], atol=1e-9)
    assert s["depth_m"][13, 20] == pytest.approx(0.7) and s["depth_m"][0, 5] == pytest.approx(
        0.6505)
    assert np.isnan(s["depth_m"][1, 1])
    coco = GraspDataset(tmp_path / "out").coco
    assert coco["annotations"][0]["negative_grasps"] == [[2.0, 1.0, 4.0, 2.0, 0.0]]
    assert coco["annotations"][0]["mask_source"] == "grasp_union"


def test_cornell_nan_rectangle_is_reported_or_listed(tmp_path):
    nan_rect = [("NaN", "NaN"), (256, 313), (277, 313), ("NaN", "NaN")]
    _cornell(tmp_path / "src", _corners(HORIZONTAL, nan_rect))
    with pytest.raises(GraspDatasetError, match=r"pcd0100cpos\.txt: rectangle 1"):
        import_cornell(tmp_path / "src", tmp_path / "out")
    assert not (tmp_path / "out").exists()
    skipped = import_cornell(tmp_path / "src", tmp_path / "out", skip_invalid=True)
    assert [s["entry"] for s in skipped] == ["rectangle 1"]
    assert GraspDataset(tmp_path / "out").coco["info"]["skipped"] == skipped


def _jacquard(root, lines: str):
    d = root / "1a2b"
    _png(d / "0_1a2b_RGB.png", np.zeros((H, W, 3), np.uint8))
    mask = np.zeros((H, W), np.uint8)
    mask[8:22, 10:30] = 255
    _png(d / "0_1a2b_mask.png", mask)
    Image.fromarray(np.full((H, W), 0.75, np.float32)).save(d / "0_1a2b_perfect_depth.tiff")
    (d / "0_1a2b_grasps.txt").write_text(lines)


def test_jacquard_angle_is_ours_in_degrees(tmp_path):
    _jacquard(tmp_path / "src", "20;15;30;16;5\n12.5;10;-90;8;3\n")
    import_jacquard(tmp_path / "src", tmp_path / "out")
    s = GraspDataset(tmp_path / "out").raw(0)
    np.testing.assert_allclose(s["target"]["grasps"],
                               [[20, 15, 16, 5, math.radians(30)], [12.5, 10, 8, 3, -math.pi / 2]],
                               rtol=1e-6)
    assert s["depth_m"][0, 0] == pytest.approx(0.75)
    assert int(s["target"]["masks"][0].sum()) == 14 * 20


def test_jacquard_errors_name_the_line(tmp_path):
    _jacquard(tmp_path / "src", "20;15;30;16;5\n20;15;0;0;3\n2;2;0;8;3\n")
    with pytest.raises(GraspDatasetError, match=r"grasps\.txt: line 1: w or h <= 0"):
        import_jacquard(tmp_path / "src", tmp_path / "out")
    skipped = import_jacquard(tmp_path / "src", tmp_path / "out", skip_invalid=True)
    assert [(s["entry"], s["reason"]) for s in skipped] == [
        ("line 1", "w or h <= 0 or non-finite: '20;15;0;0;3'"),
        ("line 2", "grasp centre off the object mask")]  # line numbers of the file


def _ocid(root, annotation: str):
    seq = root / "ARID20" / "table" / "top" / "seq01"
    seg = np.zeros((H, W), np.uint8)
    seg[5:20, 5:18] = 3
    seg[10:25, 22:36] = 5
    _png(seq / "seg_mask_labeled_combi" / "r0.png", seg)
    _png(seq / "rgb" / "r0.png", np.zeros((H, W, 3), np.uint8))
    _png(seq / "depth" / "r0.png", np.full((H, W), 800, np.uint16))
    (seq / "Annotations").mkdir()
    (seq / "Annotations" / "r0.txt").write_text(annotation)


def test_ocid_grasps_take_the_class_under_their_centre(tmp_path):
    a = [(6, 12), (16, 12), (16, 14), (6, 14)]  # centre (11, 13): class 3
    b = [(29, 12), (29, 22), (27, 22), (27, 12)]  # centre (28, 17): class 5, vertical
    _ocid(tmp_path / "src", _corners(a, b, a))
    import_ocid_grasp(tmp_path / "src", tmp_path / "out", class_names={3: "bowl"})
    ds = GraspDataset(tmp_path / "out")
    assert ds.categories == {1: "bowl", 2: "ocid_5"}
    t = ds.raw(0)["target"]
    assert t["labels"].tolist() == [1, 2] and t["grasp_object"].tolist() == [0, 0, 1]
    np.testing.assert_allclose(t["grasps"][2], [28, 17, 10, 2, -math.pi / 2], atol=1e-6)
    assert ds.raw(0)["depth_m"][0, 0] == pytest.approx(0.8)


def test_ocid_grasp_on_background_has_no_object(tmp_path):
    off = [(0, 27), (4, 27), (4, 29), (0, 29)]
    _ocid(tmp_path / "src", _corners(off))
    with pytest.raises(GraspDatasetError, match=r"r0\.txt: rectangle 0: centre on background"):
        import_ocid_grasp(tmp_path / "src", tmp_path / "out")


VOC = """<annotation><size><width>40</width><height>30</height></size>
<object><name>knife</name><index>1</index>
<bndbox><xmin>3</xmin><ymin>4</ymin><xmax>20</xmax><ymax>12</ymax></bndbox></object>
<object><name>apple</name><index>2</index>
<bndbox><xmin>25</xmin><ymin>15</ymin><xmax>40</xmax><ymax>30</ymax></bndbox></object>
</annotation>"""


def _vmrd(root, grasps: str):
    _png(root / "JPEGImages" / "00001.jpg", np.zeros((H, W, 3), np.uint8))
    (root / "Annotations").mkdir()
    (root / "Annotations" / "00001.xml").write_text(VOC)
    (root / "Grasps").mkdir()
    (root / "Grasps" / "00001.txt").write_text(grasps)


def test_vmrd_without_depth(tmp_path):
    _vmrd(tmp_path / "src", "5 8 15 8 15 10 5 10 1 e\n30 20 30 28 28 28 28 20 2 h\n")
    import_vmrd(tmp_path / "src", tmp_path / "out")
    ds = GraspDataset(tmp_path / "out")
    assert ds.categories == {1: "apple", 2: "knife"}
    s = ds[0]
    assert s["depth3"].eq(0).all()  # no-depth mode
    t = s["target"]
    assert t["boxes"].tolist() == [[2, 3, 20, 12], [24, 14, 40, 30]]
    assert t["labels"].tolist() == [2, 1] and t["grasp_object"].tolist() == [0, 1]
    np.testing.assert_allclose(t["grasps"].numpy(),
                               [[10, 9, 10, 2, 0], [29, 24, 8, 2, -math.pi / 2]], atol=1e-6)
    assert ds.coco["annotations"][0]["grasp_extra"] == [["e"]]
    assert ds.coco["images"][0]["depth_file"] is None


def test_vmrd_unknown_object_index(tmp_path):
    _vmrd(tmp_path / "src", "5 8 15 8 15 10 5 10 7\n")
    with pytest.raises(GraspDatasetError, match=r"00001\.txt: line 0: object index 7"):
        import_vmrd(tmp_path / "src", tmp_path / "out")
