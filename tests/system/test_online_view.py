"""The subject's view (4.2, Fig. 4.6): the rendered frame's size and determinism, the P300
flash drawn large where the centroid is, the selected joint and the message on the panel,
errors naming the field at fault; the recorder's MP4 and PNGs read back; no window headless."""

from __future__ import annotations

import warnings

import imageio_ffmpeg
import numpy as np
import pytest
from PIL import Image

from system.online.view import FrameRecorder, LiveWindow, ViewState, has_display, render

WIDTH = 320
CAM_H, CAM_W = 48, 64  # scaled to 320 x 240 without an observer view
TOP_H = WIDTH * CAM_H // CAM_W


def camera(seed: int = 0) -> np.ndarray:
    """A dim, textured camera image, so that bright overlays stand out."""
    rng = np.random.default_rng(seed)
    return rng.integers(20, 90, size=(CAM_H, CAM_W, 3), dtype=np.uint8)


def state(**fields) -> ViewState:
    base = dict(camera_rgb=camera(), phase="choosing", t_s=4.2)
    return ViewState(**(base | fields))


def changed_near(a: np.ndarray, b: np.ndarray, centre_px: tuple[float, float],
                 radius_px: int = 30) -> int:
    """Number of pixels within ``radius_px`` of ``centre_px`` (frame pixels) where ``a`` and
    ``b`` differ."""
    x, y = round(centre_px[0]), round(centre_px[1])
    window = np.s_[max(0, y - radius_px):y + radius_px, max(0, x - radius_px):x + radius_px]
    return int(np.any(a[window] != b[window], axis=-1).sum())


def read_back(path) -> tuple[dict, list[np.ndarray]]:
    gen = imageio_ffmpeg.read_frames(str(path))
    meta = next(gen)
    w, h = meta["size"]
    frames = [np.frombuffer(f, np.uint8).reshape(h, w, 3) for f in gen]
    return meta, frames


def test_frame_has_the_width_asked_and_a_height_fixed_by_the_images():
    plain = render(state(), WIDTH)
    assert plain.dtype == np.uint8 and plain.ndim == 3 and plain.shape[1:] == (WIDTH, 3)
    assert plain.shape[0] > TOP_H  # the camera row, then the panel
    busy = render(state(phase="locating", selected_joint=5, command="left", probability=0.9,
                        centroids=[(10, 10), (40, 30)], flashing=0, chosen=1,
                        message="EEG stream lost - robot holding",
                        joint_angles_deg=(1, 2, 3, 4, 5, 6)), WIDTH)
    assert busy.shape == plain.shape  # texts and overlays never change the size
    np.testing.assert_array_equal(render(state(), WIDTH), plain)  # deterministic
    # the camera row is the camera scaled to the width
    scaled = np.asarray(Image.fromarray(camera()).resize((WIDTH, TOP_H), Image.BILINEAR))
    np.testing.assert_array_equal(plain[:TOP_H], scaled)
    # an observer view beside it: both scaled to one row height, their widths summing to 320
    with_observer = render(state(observer_rgb=np.zeros((30, 40, 3), np.uint8)), WIDTH)
    panel_h = plain.shape[0] - TOP_H
    assert with_observer.shape == (WIDTH // 2 * CAM_H // CAM_W + panel_h, WIDTH, 3)
    # an odd camera size works too
    odd = render(state(camera_rgb=np.zeros((17, 31, 3), np.uint8)), 241)
    assert odd.shape == (round(241 * 17 / 31) + render(state(), 241).shape[0]
                         - round(241 * CAM_H / CAM_W), 241, 3)


def test_flashing_centroid_is_drawn_large_and_bright_the_others_small():
    centroids = [(12.0, 10.0), (50.0, 36.0)]
    scale = WIDTH / CAM_W
    centres = [((u + 0.5) * scale - 0.5, (v + 0.5) * scale - 0.5) for u, v in centroids]
    bare = render(state(), WIDTH)
    idle = render(state(centroids=centroids), WIDTH)
    flash = render(state(centroids=centroids, flashing=1), WIDTH)
    np.testing.assert_array_equal(  # an (N, 2) array of centroids is drawn the same
        render(state(centroids=np.array(centroids), flashing=np.int64(1)), WIDTH), flash)
    # the flash changes the pixels around its centroid, and only there
    assert changed_near(flash, idle, centres[1]) > 0
    assert changed_near(flash, idle, centres[0]) == 0
    # its marker covers far more pixels than a non-flashing one
    idle_area = changed_near(idle, bare, centres[1])
    flash_area = changed_near(flash, bare, centres[1])
    assert idle_area > 0
    assert flash_area > 4 * idle_area
    # and it is bright: its centre pixel is near white on the dim camera image
    x, y = (round(c) for c in centres[1])
    assert flash[y, x].min() > 200 and idle[y, x].max() < 200
    # the chosen object gets a ring that the same state without a choice lacks
    chosen = render(state(centroids=centroids, chosen=0), WIDTH)
    assert changed_near(chosen, idle, centres[0]) > idle_area


def test_selected_joint_and_message_show_on_the_panel():
    pan = render(state(phase="locating", selected_joint=1), WIDTH)
    tilt = render(state(phase="locating", selected_joint=5), WIDTH)
    none = render(state(phase="locating"), WIDTH)
    assert np.any(pan[TOP_H:] != tilt[TOP_H:])
    assert np.any(pan[TOP_H:] != none[TOP_H:])
    # the highlight is red (Fig. 4.6): red pixels appear on the panel only with a joint
    def red(frame):
        panel = frame[TOP_H:].astype(int)
        return int(((panel[..., 0] > 200) & (panel[..., 1] < 80) & (panel[..., 2] < 80)).sum())
    assert red(pan) > 50 and red(none) == 0
    message = render(state(message="unreachable target"), WIDTH)
    assert np.any(message[TOP_H:] != render(state(), WIDTH)[TOP_H:])
    np.testing.assert_array_equal(message[:TOP_H], render(state(), WIDTH)[:TOP_H])


def test_observer_view_marks_the_selected_joint_red():
    observer = np.full((30, 40, 3), 128, np.uint8)
    joints = [(5.0 + 6 * i, 15.0) for i in range(6)]
    pan = render(state(observer_rgb=observer, observer_joints_px=joints, selected_joint=1),
                 WIDTH)
    tilt = render(state(observer_rgb=observer, observer_joints_px=joints, selected_joint=5),
                  WIDTH)
    row_h = WIDTH // 2 * CAM_H // CAM_W
    left_half = np.s_[:row_h, WIDTH // 2:WIDTH // 2 + WIDTH // 4]
    assert np.any(pan[left_half] != tilt[left_half])


@pytest.mark.parametrize(("fields", "name"), [
    (dict(camera_rgb=np.zeros((8, 8), np.uint8)), "camera_rgb"),
    (dict(camera_rgb=np.zeros((8, 8, 3), np.float32)), "camera_rgb"),
    (dict(camera_rgb=np.zeros((8, 8, 4), np.uint8)), "camera_rgb"),
    (dict(observer_rgb=np.zeros((8, 8, 3), np.int16)), "observer_rgb"),
    (dict(centroids=[(1.0, 2.0)], flashing=1), "flashing"),
    (dict(centroids=[(1.0, 2.0)], chosen=-1), "chosen"),
    (dict(flashing=0), "flashing"),
    (dict(centroids=[(1.0, float("nan"))]), r"centroids\[0\]"),
    (dict(selected_joint=3), "selected_joint"),
    (dict(probability=1.5), "probability"),
    (dict(t_s=float("inf")), "t_s"),
    (dict(joint_angles_deg=(0.0,) * 5), "joint_angles_deg"),
    (dict(observer_joints_px=[(0.0, 0.0)] * 6), "observer_rgb"),
])
def test_bad_input_names_the_field(fields, name):
    with pytest.raises(ValueError, match=name):
        render(state(**fields), WIDTH)


def test_bad_width_is_refused():
    with pytest.raises(ValueError, match="width_px"):
        render(state(), 100)


def solid(colour, h: int = 32, w: int = 48) -> np.ndarray:
    return np.broadcast_to(np.array(colour, np.uint8), (h, w, 3)).copy()


def test_recorder_writes_every_frame_with_repeats_and_the_pngs(tmp_path):
    mp4 = tmp_path / "video" / "trial.mp4"
    pngs = tmp_path / "png"
    frames = [solid((200, 30, 30)), solid((30, 200, 30)), solid((30, 30, 200)),
              solid((200, 200, 30)), solid((30, 200, 200))]
    repeats = [1, 3, 1, 2, 1]
    with FrameRecorder(mp4, fps=5, png_dir=pngs, png_every=2) as recorder:
        for frame, repeat in zip(frames, repeats, strict=True):
            recorder.add(frame, repeat=repeat)
        assert not mp4.exists()  # nothing under the final name before the end
    written = recorder.close()
    names = [f"frame_{i:05d}.png" for i in (0, 2, 4)]
    assert written == [mp4] + [pngs / n for n in names]
    assert sorted(p.name for p in mp4.parent.iterdir()) == ["trial.mp4"]  # no temp file left
    assert sorted(p.name for p in pngs.iterdir()) == names
    for i, name in zip((0, 2, 4), names, strict=True):  # PNGs are lossless
        np.testing.assert_array_equal(np.asarray(Image.open(pngs / name)), frames[i])
    meta, video = read_back(mp4)
    assert tuple(meta["size"]) == (48, 32)
    assert len(video) == sum(repeats)
    expected = [f for f, r in zip(frames, repeats, strict=True) for _ in range(r)]
    for got, want in zip(video, expected, strict=True):  # H.264 is lossy: colours within 12
        assert np.abs(got.mean((0, 1)) - want.mean((0, 1))).max() < 12


def test_recorder_pads_odd_sizes_and_refuses_a_size_change(tmp_path):
    mp4 = tmp_path / "odd.mp4"
    recorder = FrameRecorder(mp4, fps=10)
    recorder.add(solid((120, 120, 120), 33, 47))
    with pytest.raises(ValueError, match=r"frame 1 is 32x48.*33x47"):
        recorder.add(solid((120, 120, 120), 32, 48))
    recorder.add(solid((120, 120, 120), 33, 47), repeat=2)
    assert recorder.close() == [mp4]
    meta, video = read_back(mp4)
    assert tuple(meta["size"]) == (48, 34) and len(video) == 3
    assert [p.name for p in tmp_path.iterdir()] == ["odd.mp4"]


def test_recorder_finalises_on_an_exception_and_refuses_bad_arguments(tmp_path):
    mp4 = tmp_path / "crash.mp4"
    with pytest.raises(RuntimeError, match="boom"), FrameRecorder(mp4) as recorder:
        recorder.add(solid((10, 10, 10)))
        recorder.add(solid((250, 250, 250)))
        raise RuntimeError("boom")
    assert len(read_back(mp4)[1]) == 2
    assert [p.name for p in tmp_path.iterdir()] == ["crash.mp4"]
    with pytest.raises(RuntimeError, match="closed"):
        recorder.add(solid((0, 0, 0)))
    with pytest.raises(ValueError, match="frame 0"):
        FrameRecorder(None, png_dir=tmp_path / "p").add(np.zeros((4, 4, 3), np.float64))
    with pytest.raises(ValueError, match="mp4_path or png_dir"):
        FrameRecorder(None)
    with pytest.raises(ValueError, match="fps"):
        FrameRecorder(mp4, fps=0)
    with pytest.raises(ValueError, match="png_every"):
        FrameRecorder(None, png_dir=tmp_path, png_every=0)
    with pytest.raises(ValueError, match="repeat"):
        FrameRecorder(None, png_dir=tmp_path / "q").add(solid((0, 0, 0)), repeat=0)
    assert FrameRecorder(tmp_path / "empty.mp4").close() == []  # no frame, no file
    assert not (tmp_path / "empty.mp4").exists()


def test_live_window_without_a_display_does_nothing(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert not has_display()
    with LiveWindow("test") as window:
        assert not window.available
        assert window.show(render(state(), WIDTH)) is None
    assert not window.available


def test_live_window_shows_frames_until_the_user_closes_it(monkeypatch):
    """The window path on matplotlib's Agg canvas standing in for a GUI toolkit."""
    import matplotlib.pyplot as plt

    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(LiveWindow, "_GUI_BACKENDS", ("Agg",))
    window = LiveWindow("test")
    assert window.available
    frame = render(state(), WIDTH)
    with warnings.catch_warnings():  # plt.show on Agg warns that it cannot show
        warnings.simplefilter("ignore", UserWarning)
        window.show(frame)
    np.testing.assert_array_equal(window._image.get_array(), frame)
    window.show(frame[::-1])  # the same size: the image is updated in place
    np.testing.assert_array_equal(window._image.get_array(), frame[::-1])
    plt.close(window._fig)  # the user closes the window
    window.show(frame)
    assert not window.available
    window.close()
