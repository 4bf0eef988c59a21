"""The generator's speed-ups change no data: scenes match digests recorded before them.

The expected digests were taken from the generator as it was before its speed-ups (the
table's tile painted before physics, the depth noise drawn before the visibility check, the
grasp analysis on the whole image, one process). Per image: SHA-256 (first 16 hex digits) of
the image entry and of its annotations (canonical JSON: boxes, areas, RLE masks, grasps), of
the RLE masks alone, of the RGB pixels and of the depth array.

The RGB pixels come from pybullet's CPU renderer, whose shading can differ in the last bit
between CPU models (the masks, depth and annotations do not): they are compared exactly where
a fixed reference render reproduces the one recorded with the digests, else by their mean
colour.
"""

from __future__ import annotations

import hashlib
import json
import tempfile
from pathlib import Path

import numpy as np
import pybullet as pb
import pybullet_data
import pytest
from PIL import Image
from scipy import ndimage

from oognet.sim import generate
from oognet.sim.antipodal import _BOX_MARGIN_PX, SMOOTH_SIGMA_PX, _mask_box, _smoothed_gradient
from oognet.sim.generate import generate_dataset
from oognet.sim.texture import TILE_PX, TableTexture

RENDERER_FINGERPRINT = "d7514ec901e8e5a4"  # _renderer_fingerprint() where the digests were made

# seed -> (digest of the dataset's "info", per image: entry, annotations, rle, rgb, depth,
# mean RGB of the image)
EXPECTED = {
    123: ("06438c5bb99f03b1", [
        ("bc9914c530bae745", "e2d09652767ccf8e", "4faae653f99e000c", "fac6a4519b311dde",
         "22bf57ff004fa18e", (145.84, 115.29, 186.34)),
        ("1e4c4feaee116a45", "341ab61b95991a93", "7257f22d0929818c", "c049f58495d38543",
         "dc7c2d0ed20d871b", (109.93, 193.62, 127.76)),
        ("ba5bdc157ed0d68f", "1c913e94d881db57", "20a032cd9fa72744", "a3fd37e748764c6b",
         "8b4d78ca226eb2c0", (135.39, 135.68, 112.92)),
    ]),
    7: ("08a827279965d6c7", [
        ("40a88141b641fd0b", "bcc74d3cb32b60f8", "371e4c18a42b83b1", "9cf077bfe5dd1c0a",
         "807d9801c1eca6ce", (51.01, 76.77, 137.03)),
        ("7a718680894bdc60", "b704fa2fd11ac4ff", "afdbeda46c94d5aa", "364cf9084d90646b",
         "01722dc7dc027369", (112.31, 194.26, 75.65)),
    ]),
}


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16]


def _canonical(obj: object) -> bytes:
    return json.dumps(obj, sort_keys=True).encode()


def _digests(root: Path) -> tuple[str, list[tuple]]:
    """The dataset's digests in the layout of :data:`EXPECTED`."""
    coco = json.loads((root / "annotations.json").read_text())
    images = []
    for im in coco["images"]:
        anns = [a for a in coco["annotations"] if a["image_id"] == im["id"]]
        rgb = np.asarray(Image.open(root / im["file_name"]).convert("RGB"))
        depth = np.load(root / im["depth_file"]).astype(np.float32)
        images.append((_sha(_canonical(im)), _sha(_canonical(anns)),
                       _sha(_canonical([a["segmentation"] for a in anns])),
                       _sha(rgb.tobytes()), _sha(depth.tobytes()),
                       tuple(float(v) for v in rgb.reshape(-1, 3).mean(axis=0))))
    return _sha(_canonical(coco["info"])), images


def _renderer_fingerprint() -> str:
    """Hash of a small fixed render (a duck on the plane, shadows on) by raw pybullet calls,
    independent of the generator: it tells whether this CPU shades like the recording one."""
    client = pb.connect(pb.DIRECT)
    try:
        pb.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=client)
        pb.loadURDF("plane.urdf", physicsClientId=client)
        pb.loadURDF("duck_vhacd.urdf", [0, 0, 0.03], pb.getQuaternionFromEuler([0.3, 0.2, 1.0]),
                    physicsClientId=client)
        view = pb.computeViewMatrix([0.05, 0.02, 0.5], [0, 0, 0], [0, 1, 0])
        proj = pb.computeProjectionMatrixFOV(40, 4 / 3, 0.1, 3.0)
        _, _, rgba, _, _ = pb.getCameraImage(
            80, 60, view, proj, lightDirection=(0.4, -0.3, 1.0), lightColor=(0.9, 0.95, 1.0),
            lightAmbientCoeff=0.5, lightDiffuseCoeff=0.45, shadow=1,
            renderer=pb.ER_TINY_RENDERER, physicsClientId=client)
        return _sha(np.asarray(rgba, np.uint8).tobytes())
    finally:
        pb.disconnect(client)


@pytest.mark.parametrize(("seed", "n_images", "workers"), [(123, 3, 2), (7, 2, 1)])
def test_generator_reproduces_the_recorded_scenes(tmp_path, seed, n_images, workers):
    # two workers render scene i after other scenes than one process would: the scenes must
    # not depend on a world's history
    root = tmp_path / "d"
    stats = generate_dataset(root, n_images=n_images, seed=seed, progress=False, n_preview=0,
                             workers=workers)
    assert stats.workers == workers and stats.images == n_images
    info, images = _digests(root)
    expected_info, expected = EXPECTED[seed]
    assert info == expected_info
    exact_rgb = _renderer_fingerprint() == RENDERER_FINGERPRINT
    for k, (got, want) in enumerate(zip(images, expected[:n_images], strict=True)):
        assert got[:3] == want[:3], f"image {k + 1}: entry, annotations or masks changed"
        assert got[4] == want[4], f"image {k + 1}: depth changed"
        if exact_rgb:
            assert got[3] == want[3], f"image {k + 1}: pixels changed"
        else:  # another CPU's shading: last-bit differences only
            np.testing.assert_allclose(got[5], want[5], atol=1.0)


@pytest.mark.parametrize("where", ["inside", "top_left", "bottom_right", "full_width"])
def test_smoothed_gradient_on_the_box_equals_the_whole_image(where):
    h, w = 120, 160
    yy, xx = np.mgrid[:h, :w]
    centre = {"inside": (60, 80), "top_left": (3, 2), "bottom_right": (118, 157),
              "full_width": (60, 80)}[where]
    mask = (yy - centre[0]) ** 2 / 300 + (xx - centre[1]) ** 2 / 150 < 1
    if where == "full_width":
        mask |= (yy > 50) & (yy < 58)
    whole_gy, whole_gx = np.gradient(ndimage.gaussian_filter(mask.astype(float), SMOOTH_SIGMA_PX))
    box = _mask_box(mask, _BOX_MARGIN_PX)
    assert box is not None
    (r0, r1), (c0, c1) = box
    gy, gx = _smoothed_gradient(mask, box)
    assert gy.shape == gx.shape == (r1 - r0, c1 - c0)
    # every pixel except a box edge that lies inside the image (one-sided difference there)
    a0, a1 = int(r0 > 0), (r1 - r0) - int(r1 < h)
    b0, b1 = int(c0 > 0), (c1 - c0) - int(c1 < w)
    np.testing.assert_array_equal(gy[a0:a1, b0:b1], whole_gy[r0 + a0:r0 + a1, c0 + b0:c0 + b1])
    np.testing.assert_array_equal(gx[a0:a1, b0:b1], whole_gx[r0 + a0:r0 + a1, c0 + b0:c0 + b1])
    assert np.abs(gx).max() > 0.05  # the edge is in the box
    assert _mask_box(np.zeros((4, 4), bool), 2) is None


def _direct_tile(texture: TableTexture, mix: np.ndarray) -> np.ndarray:
    """The tile's formula on the whole float32 array at once."""
    base = np.asarray(texture.base_rgb, np.float32)
    accent = np.asarray(texture.accent_rgb, np.float32)
    return np.round(255 * (base + mix[..., None] * (accent - base))).astype(np.uint8)


def test_texture_tiles_equal_the_direct_formula():
    base, accent = (0.31, 0.47, 0.83), (0.52, 0.26, 0.61)
    plain = TableTexture("plain", base, accent)
    np.testing.assert_array_equal(plain.image(),
                                  _direct_tile(plain, np.zeros((TILE_PX, TILE_PX), np.float32)))
    checker = TableTexture("checker", base, accent, frequency=8)
    cells = np.floor(np.arange(TILE_PX, dtype=np.float32) / TILE_PX * 8).astype(int)
    parity = ((cells[:, None] + cells[None, :]) % 2).astype(np.float32)
    tile = checker.image()
    np.testing.assert_array_equal(tile, _direct_tile(checker, parity))
    assert len(np.unique(tile.reshape(-1, 3), axis=0)) == 2
    mix = np.random.default_rng(0).random((64, 48), dtype=np.float32)  # as wood and noise
    np.testing.assert_array_equal(checker._colours(mix), _direct_tile(checker, mix))


def test_workers_must_be_positive(tmp_path):
    with pytest.raises(ValueError, match="workers must be >= 1 or None, got 0"):
        generate_dataset(tmp_path / "d", n_images=1, workers=0)


@pytest.mark.parametrize("workers", [1, 2])
def test_a_worker_error_reaches_the_caller_and_leaves_nothing(tmp_path, monkeypatch, workers):
    monkeypatch.setattr(generate, "MAX_ATTEMPTS", 0)  # every scene fails (the workers fork)
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))  # the texture folders go here
    out = tmp_path / "out"
    out.mkdir()
    with pytest.raises(RuntimeError, match="image 0: no acceptable scene in 0 tries"):
        generate_dataset(out / "d", n_images=2, workers=workers, progress=False)
    assert list(out.iterdir()) == []  # the dataset's temporary folder went
    assert list(scratch.iterdir()) == []  # and so did the (terminated) workers' textures
