"""What the subject sees during an online trial (4.2, Fig. 4.6, 4.5.3), and the tools that
show it live or record it.

The subject watches the arm camera's feed on a monitor (4.2). While locating the object, the
joint that MI turns is named on the screen and highlighted (Fig. 4.6: the selected joint in
red, the other joints in green, its rotation axis dotted); while choosing, the centroids of the
detected objects flash one at a time in random order, the oddball stimulus of the P300 (4.2,
Algorithm 3). :func:`render` draws one such frame from a :class:`ViewState`: the camera with
its overlays, a fixed observer view of the robot and table beside it when given, and a text
panel below (phase, trial time, selected joint, the last decoded command with its probability,
a status message, the joint angles). The random flashing order is the caller's: a state names
the centroid that flashes now, so the same state always gives the same pixels.

:class:`FrameRecorder` writes rendered frames to an H.264 MP4 (imageio-ffmpeg's bundled
ffmpeg) and/or PNG files, so a headless run can be watched afterwards; :class:`LiveWindow`
shows them in a matplotlib window where a display exists and does nothing elsewhere.

Layout of a frame of width ``width_px`` (all sizes in pixels): the top row holds the camera
image and, when given, the observer image, both scaled to one row height ``row_h`` so that
their widths add up to ``width_px`` (without an observer image the camera fills the width);
below it a text panel whose height depends only on ``width_px``. A frame's size therefore
depends only on ``width_px``, the camera image's size and the observer image's size (or its
absence), never on the texts or overlays.
"""

from __future__ import annotations

import math
import operator
import os
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from functools import lru_cache
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from bcirun.files import atomic_write

JOINT_NAMES = {1: "joint 1 (pan)", 5: "joint 5 (tilt)"}  # 4.2: the two joints MI turns
MIN_WIDTH_PX = 240  # narrower panels cannot hold the text lines

_BACKGROUND = (24, 24, 28)
_TEXT = (235, 235, 235)
_DIM_TEXT = (150, 150, 155)
_SELECTED = (230, 40, 40)  # Fig. 4.6: the selected joint in red
_JOINT = (40, 200, 70)  # Fig. 4.6: the other joints in green
_FLASH = (255, 255, 255)  # the oddball stimulus: large and bright
_FLASH_RING = (255, 220, 0)
_IDLE_MARK = (120, 120, 120)  # centroids that do not flash: small and dim
_OUTLINE = (0, 0, 0)
_CHOSEN = (0, 230, 255)
_MESSAGE = (255, 190, 60)
_BAR = (70, 160, 255)
_PHASE_COLOURS = {"locating": (60, 120, 230), "choosing": (220, 150, 30),
                  "grasping": (50, 170, 80), "done": (130, 130, 140)}
_OTHER_PHASE = (100, 100, 110)
_N_JOINTS = 6
_PANEL_LINES = 5  # phase and time, joint, command and bar, message, joint angles

Point = tuple[float, float]


@dataclass
class ViewState:
    """Everything one displayed frame shows.

    Attributes
    ----------
    camera_rgb : np.ndarray
        (H, W, 3) uint8, the arm camera's image (480 x 640 in the system; any size works).
    phase : str
        ``"locating"``, ``"choosing"``, ``"grasping"``, ``"done"`` or any other text.
    t_s : float
        Trial time (s).
    selected_joint : int or None
        1 (pan) or 5 (tilt), the joint MI turns while locating (4.2); shown as
        ``"joint 1 (pan)"`` / ``"joint 5 (tilt)"`` and highlighted in red, with arrows on the
        camera image along the direction that joint moves the view.
    command : str or None
        The last decoded command, e.g. ``"left"``, ``"feet"``, ``"no MI"``,
        ``"P300 on object 2"``.
    probability : float or None
        The command's probability in [0, 1], shown as a percentage and a bar.
    centroids : list of (float, float)
        (u, v) pixels of the detected objects' centroids in ``camera_rgb`` (eq. 4.3).
    flashing : int or None
        Index into ``centroids`` of the one flashing now, drawn large and bright; the others
        are drawn small and dim.
    chosen : int or None
        Index into ``centroids`` of the chosen object, drawn with a distinct ring.
    message : str
        A status line, e.g. ``"EEG stream lost - robot holding"``, ``"unreachable target"``.
    observer_rgb : np.ndarray or None
        (h, w, 3) uint8 fixed view of the robot and table, shown beside the camera.
    observer_joints_px : list of (float, float)
        Empty, or the six joints' (u, v) pixels in ``observer_rgb``, drawn as circles as in
        Fig. 4.6: green, the selected joint red.
    observer_axis_px : ((float, float), (float, float)) or None
        Two points (pixels in ``observer_rgb``) on the selected joint's rotation axis, drawn as
        a dotted red line (Fig. 4.6).
    joint_angles_deg : tuple of 6 floats or None
        The joint angles (degrees), listed on the panel; the selected joint's in red.
    """

    camera_rgb: np.ndarray
    phase: str
    t_s: float
    selected_joint: int | None = None
    command: str | None = None
    probability: float | None = None
    centroids: list[Point] = field(default_factory=list)
    flashing: int | None = None
    chosen: int | None = None
    message: str = ""
    observer_rgb: np.ndarray | None = None
    observer_joints_px: list[Point] = field(default_factory=list)
    observer_axis_px: tuple[Point, Point] | None = None
    joint_angles_deg: tuple[float, ...] | None = None

    def validate(self) -> None:
        """Check every field; raise ``ValueError`` naming the first one at fault.

        Called by :func:`render` (not at construction, so that a loop may update a state's
        fields one by one between frames).
        """
        _check_rgb("camera_rgb", self.camera_rgb)
        if self.observer_rgb is not None:
            _check_rgb("observer_rgb", self.observer_rgb)
        if not isinstance(self.phase, str):
            raise ValueError(f"phase must be a str, got {type(self.phase).__name__}")
        if not isinstance(self.message, str):
            raise ValueError(f"message must be a str, got {type(self.message).__name__}")
        if self.command is not None and not isinstance(self.command, str):
            raise ValueError(f"command must be a str or None, got {type(self.command).__name__}")
        _check_finite("t_s", self.t_s)
        if self.selected_joint is not None and (
                isinstance(self.selected_joint, bool) or self.selected_joint not in JOINT_NAMES):
            raise ValueError(f"selected_joint must be 1 (pan), 5 (tilt) or None, "
                             f"got {self.selected_joint!r}")
        if self.probability is not None:
            _check_finite("probability", self.probability)
            if not 0.0 <= float(self.probability) <= 1.0:
                raise ValueError(f"probability must lie in [0, 1], got {self.probability!r}")
        _check_points("centroids", self.centroids)
        _check_index("flashing", self.flashing, len(self.centroids))
        _check_index("chosen", self.chosen, len(self.centroids))
        _check_points("observer_joints_px", self.observer_joints_px)
        if len(self.observer_joints_px) not in (0, _N_JOINTS):
            raise ValueError(f"observer_joints_px must hold {_N_JOINTS} points or none, "
                             f"got {len(self.observer_joints_px)}")
        if self.observer_axis_px is not None:
            _check_points("observer_axis_px", self.observer_axis_px)
            if len(self.observer_axis_px) != 2:
                raise ValueError(f"observer_axis_px must hold 2 points, "
                                 f"got {len(self.observer_axis_px)}")
        if (len(self.observer_joints_px) or self.observer_axis_px is not None) \
                and self.observer_rgb is None:
            raise ValueError("observer_joints_px / observer_axis_px need observer_rgb")
        if self.joint_angles_deg is not None:
            if len(self.joint_angles_deg) != _N_JOINTS:
                raise ValueError(f"joint_angles_deg must hold {_N_JOINTS} angles, "
                                 f"got {len(self.joint_angles_deg)}")
            for i, angle in enumerate(self.joint_angles_deg):
                _check_finite(f"joint_angles_deg[{i}]", angle)


def render(state: ViewState, width_px: int = 960) -> np.ndarray:
    """Compose the frame the subject sees (4.2, Fig. 4.6).

    Parameters
    ----------
    state : ViewState
        What to show; validated first.
    width_px : int
        Width of the frame (pixels), at least ``MIN_WIDTH_PX``.

    Returns
    -------
    np.ndarray
        (height, width_px, 3) uint8: the camera with its overlays | the observer view, above
        the text panel. The height depends only on ``width_px`` and the two images' sizes (see
        the module's docstring). The same state gives the same pixels.

    Raises
    ------
    ValueError
        A field of ``state`` that is malformed (named in the message), or a ``width_px`` below
        ``MIN_WIDTH_PX``.
    """
    if isinstance(width_px, bool) or not isinstance(width_px, int) or width_px < MIN_WIDTH_PX:
        raise ValueError(f"width_px must be an int >= {MIN_WIDTH_PX}, got {width_px!r}")
    state.validate()
    cam_h, cam_w = state.camera_rgb.shape[:2]
    if state.observer_rgb is None:
        row_h = max(1, round(width_px * cam_h / cam_w))
        cam_out_w = width_px
    else:
        obs_h, obs_w = state.observer_rgb.shape[:2]
        row_h = max(1, round(width_px / (cam_w / cam_h + obs_w / obs_h)))
        cam_out_w = min(width_px - 1, max(1, round(row_h * cam_w / cam_h)))
    font = _font(max(11, round(width_px / 60)))
    line_h = _line_height(font)
    pad = line_h // 3
    panel_h = _PANEL_LINES * line_h + 2 * pad

    canvas = Image.new("RGB", (width_px, row_h + panel_h), _BACKGROUND)
    camera = _resized(state.camera_rgb, cam_out_w, row_h)
    _draw_camera_overlays(ImageDraw.Draw(camera), state, camera.size, cam_out_w / cam_w,
                          row_h / cam_h)
    canvas.paste(camera, (0, 0))
    if state.observer_rgb is not None:
        obs_out_w = width_px - cam_out_w
        observer = _resized(state.observer_rgb, obs_out_w, row_h)
        obs_h, obs_w = state.observer_rgb.shape[:2]
        _draw_observer_overlays(ImageDraw.Draw(observer), state, observer.size,
                                obs_out_w / obs_w, row_h / obs_h)
        canvas.paste(observer, (cam_out_w, 0))
    _draw_panel(ImageDraw.Draw(canvas), state, font, top=row_h + pad, left=pad,
                width=width_px - 2 * pad, line_h=line_h)
    return np.asarray(canvas, dtype=np.uint8).copy()


class FrameRecorder:
    """Writes rendered frames to an MP4 and/or PNG files, for headless machines.

    The MP4 is H.264 in yuv420p (playable by common players) through imageio-ffmpeg's bundled
    ffmpeg; frames of odd width or height are padded with black to even sizes, which yuv420p
    needs. It is written to a temporary file beside the target and renamed on close (through
    ``bcirun.files.atomic_write``), so an interrupted run never leaves a broken file under the
    final name. PNGs, of the frames as given (unpadded), are written atomically one by one as
    ``frame_00000.png``, ... numbered by the index of the :meth:`add` call.

    Parameters
    ----------
    mp4_path : path or None
        Target MP4 file, or None for PNGs only.
    fps : float
        Video frame rate (frames per second), > 0.
    png_dir : path or None
        Folder for PNG files (created if missing), or None for no PNGs.
    png_every : int
        Save every ``png_every``-th added frame as PNG (1: all of them).

    Raises
    ------
    ValueError
        Neither an MP4 path nor a PNG folder, a non-positive ``fps`` or ``png_every < 1``.

    Notes
    -----
    All frames must have the same size. Closing without any frame writes no MP4. On leaving a
    ``with`` block, also through an exception, the video holds the frames added until then.
    """

    _QUALITY = 7  # imageio-ffmpeg's scale, 1-10: crf 15, panel text stays sharp

    def __init__(self, mp4_path: str | os.PathLike | None, fps: float = 10.0,
                 png_dir: str | os.PathLike | None = None, png_every: int = 1) -> None:
        if mp4_path is None and png_dir is None:
            raise ValueError("FrameRecorder needs mp4_path or png_dir (or both), got neither")
        if isinstance(fps, bool) or not isinstance(fps, int | float) or not math.isfinite(fps) \
                or fps <= 0:
            raise ValueError(f"fps must be a finite number > 0, got {fps!r}")
        if isinstance(png_every, bool) or not isinstance(png_every, int) or png_every < 1:
            raise ValueError(f"png_every must be an int >= 1, got {png_every!r}")
        self.mp4_path = None if mp4_path is None else Path(mp4_path)
        self.png_dir = None if png_dir is None else Path(png_dir)
        self.fps = float(fps)
        self.png_every = png_every
        self._n_added = 0
        self._size: tuple[int, int] | None = None  # (height, width) of the first frame
        self._writer: Any = None  # imageio-ffmpeg's write_frames generator
        self._tmp: Path | None = None
        self._written: list[Path] = []
        self._closed = False

    def add(self, frame: np.ndarray, repeat: int = 1) -> None:
        """Append ``frame`` ((H, W, 3) uint8), held for ``repeat`` video frames.

        Raises
        ------
        ValueError
            A malformed frame, a size other than the first frame's (naming the frame index and
            both sizes), or ``repeat < 1``.
        RuntimeError
            The recorder is closed.
        """
        if self._closed:
            raise RuntimeError("FrameRecorder is closed; open a new one to record more")
        index = self._n_added
        _check_rgb(f"frame {index}", frame)
        if isinstance(repeat, bool) or not isinstance(repeat, int) or repeat < 1:
            raise ValueError(f"repeat must be an int >= 1, got {repeat!r}")
        size = frame.shape[:2]
        if self._size is None:
            self._size = size
        elif size != self._size:
            raise ValueError(f"frame {index} is {size[0]}x{size[1]} (HxW), but the first "
                             f"frame was {self._size[0]}x{self._size[1]}; all frames of a "
                             "recording must have one size")
        if self.mp4_path is not None:
            padded = np.ascontiguousarray(_pad_even(frame))
            if self._writer is None:
                self._start_video(padded.shape[1], padded.shape[0])
            try:
                for _ in range(repeat):
                    self._writer.send(padded)
            except BaseException:
                self._abort_video()
                raise
        if self.png_dir is not None and index % self.png_every == 0:
            image = Image.fromarray(frame)
            path = self.png_dir / f"frame_{index:05d}.png"
            self._written.append(atomic_write(path, lambda p: image.save(p)))
        self._n_added += 1

    def close(self) -> list[Path]:
        """Finish the video and rename it to its final name; return every file written (the
        MP4 first, if any, then the PNGs). Closing twice returns the same list."""
        if self._closed:
            return list(self._written)
        self._closed = True
        if self._writer is not None:
            writer, tmp = self._writer, self._tmp
            self._writer = None
            try:
                writer.close()  # waits for ffmpeg to write the file's index
                # reuse the atomic helper for the rename and the permissions: its own
                # temporary file is replaced by the finished video, then renamed to the target
                atomic_write(self.mp4_path, lambda p: os.replace(tmp, p))
            finally:
                tmp.unlink(missing_ok=True)
            self._written.insert(0, self.mp4_path)
        return list(self._written)

    def __enter__(self) -> FrameRecorder:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def _start_video(self, width: int, height: int) -> None:
        """Start ffmpeg on a temporary file beside the target (its name keeps the ``.mp4``
        suffix, from which ffmpeg picks the container)."""
        import imageio_ffmpeg

        self.mp4_path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{self.mp4_path.stem}.",
                                   suffix=f".tmp{self.mp4_path.suffix}",
                                   dir=self.mp4_path.parent)
        os.close(fd)
        self._tmp = Path(tmp)
        try:
            self._writer = imageio_ffmpeg.write_frames(
                tmp, size=(width, height), fps=Fraction(self.fps).limit_denominator(1001),
                codec="libx264", pix_fmt_out="yuv420p", quality=self._QUALITY,
                macro_block_size=2, ffmpeg_log_level="error")
            self._writer.send(None)  # starts ffmpeg
        except BaseException:
            self._abort_video()
            raise

    def _abort_video(self) -> None:
        """Stop ffmpeg and delete the temporary file; the target is left as it was."""
        writer, self._writer = self._writer, None
        try:
            if writer is not None:
                writer.close()
        finally:
            if self._tmp is not None:
                self._tmp.unlink(missing_ok=True)
            self._closed = True


def has_display() -> bool:
    """Whether a graphical display is announced (``DISPLAY`` or ``WAYLAND_DISPLAY`` set)."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class LiveWindow:
    """Shows frames in a window where a display exists, otherwise does nothing.

    Where :func:`has_display` holds, the window is a matplotlib figure on a GUI backend: the
    current one if it is interactive, else the first of Tk, Qt, GTK, wx whose toolkit imports
    (this switches pyplot's backend for the process; figures saved with ``savefig`` are not
    affected). A toolkit that imports but cannot open the display (a stale ``DISPLAY``) ends
    the search. ``available`` says whether a window is open; it turns False when the user
    closes the window, after which :meth:`show` is a no-op.

    Parameters
    ----------
    title : str
        The window's title.
    """

    _GUI_BACKENDS = ("TkAgg", "QtAgg", "GTK4Agg", "GTK3Agg", "WXAgg", "MacOSX")

    def __init__(self, title: str = "online BCI") -> None:
        self.title = title
        self.available = False
        self._plt: Any = None
        self._fig: Any = None
        self._image: Any = None
        if has_display():
            self._open()

    def show(self, frame: np.ndarray) -> None:
        """Show ``frame`` ((H, W, 3) uint8) in the window; a no-op without a window."""
        if not self.available:
            return
        if not self._plt.fignum_exists(self._fig.number):  # closed by the user
            self.available = False
            return
        if self._image is None or self._image.get_array().shape != frame.shape:
            self._fig.clf()
            ax = self._fig.add_axes((0.0, 0.0, 1.0, 1.0))
            ax.set_axis_off()
            self._image = ax.imshow(frame, interpolation="nearest")
            self._plt.show(block=False)
        else:
            self._image.set_data(frame)
        self._fig.canvas.draw()
        self._fig.canvas.flush_events()

    def close(self) -> None:
        """Close the window (if any)."""
        if self._fig is not None:
            self._plt.close(self._fig)
            self._fig = None
        self.available = False

    def __enter__(self) -> LiveWindow:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def _open(self) -> None:
        """Open the figure on the first GUI backend that works; restore the previous backend
        when none does."""
        import matplotlib
        import matplotlib.pyplot as plt

        previous = matplotlib.get_backend()
        candidates = [b for b in self._GUI_BACKENDS if b.lower() == previous.lower()]
        candidates += [b for b in self._GUI_BACKENDS if b.lower() != previous.lower()]
        for backend in candidates:
            try:
                plt.switch_backend(backend)
            except ImportError:  # toolkit not installed: try the next one
                continue
            try:
                self._fig = plt.figure(num=self.title)
            except Exception:  # the toolkit loads but cannot open the display
                break
            self._plt = plt
            self.available = True
            return
        plt.switch_backend(previous)


# --- drawing -------------------------------------------------------------------------------


def _draw_camera_overlays(draw: ImageDraw.ImageDraw, state: ViewState, size: tuple[int, int],
                          sx: float, sy: float) -> None:
    """Centroids (flashing one large and bright, the others small and dim, the chosen one
    ringed) and the selected joint's direction arrows, on the camera image scaled by
    (``sx``, ``sy``) to ``size`` (width, height)."""
    width, height = size
    unit = max(2, min(width, height) // 90)
    r_small, r_flash = unit, 4 * unit
    for i, (u, v) in enumerate(state.centroids):
        x, y = _scaled((u, v), sx, sy)
        if i == state.flashing:
            _disc(draw, x, y, r_flash + unit, _FLASH_RING)
            _disc(draw, x, y, r_flash, _FLASH)
        else:
            _disc(draw, x, y, r_small, _IDLE_MARK, outline=_OUTLINE)
        if i == state.chosen:
            r = r_flash + 3 * unit
            draw.ellipse((x - r, y - r, x + r, y + r), outline=_CHOSEN, width=max(2, unit))
    if state.selected_joint is not None:
        _draw_direction_arrows(draw, state.selected_joint, width, height, 3 * unit)


def _draw_direction_arrows(draw: ImageDraw.ImageDraw, joint: int, width: int, height: int,
                           size: int) -> None:
    """Two red triangles at the image's edges: left/right for the pan joint 1, up/down for the
    tilt joint 5 (4.2: the directions left/right MI turns the view)."""
    margin = size // 2
    if joint == 1:
        cy = height / 2
        draw.polygon([(margin, cy), (margin + size, cy - size), (margin + size, cy + size)],
                     fill=_SELECTED, outline=_OUTLINE)
        right = width - 1 - margin
        draw.polygon([(right, cy), (right - size, cy - size), (right - size, cy + size)],
                     fill=_SELECTED, outline=_OUTLINE)
    else:
        cx = width / 2
        draw.polygon([(cx, margin), (cx - size, margin + size), (cx + size, margin + size)],
                     fill=_SELECTED, outline=_OUTLINE)
        bottom = height - 1 - margin
        draw.polygon([(cx, bottom), (cx - size, bottom - size), (cx + size, bottom - size)],
                     fill=_SELECTED, outline=_OUTLINE)


def _draw_observer_overlays(draw: ImageDraw.ImageDraw, state: ViewState,
                            size: tuple[int, int], sx: float, sy: float) -> None:
    """Fig. 4.6 on the observer view scaled by (``sx``, ``sy``) to ``size`` (width, height):
    joints as green circles, the selected one red, and its rotation axis as a dotted red
    line."""
    width, height = size
    unit = max(2, min(width, height) // 90)
    if state.observer_axis_px is not None:
        p0, p1 = (_scaled(p, sx, sy) for p in state.observer_axis_px)
        _dotted_line(draw, p0, p1, _SELECTED, width=max(1, unit // 2), dash=2 * unit)
    for joint, point in enumerate(state.observer_joints_px, start=1):
        x, y = _scaled(point, sx, sy)
        colour = _SELECTED if joint == state.selected_joint else _JOINT
        r = 2 * unit
        draw.ellipse((x - r, y - r, x + r, y + r), outline=colour, width=max(2, unit // 2 + 1))


def _draw_panel(draw: ImageDraw.ImageDraw, state: ViewState, font: ImageFont.ImageFont,
                top: int, left: int, width: int, line_h: int) -> None:
    """The text panel: phase and time, selected joint, command with a probability bar,
    message, joint angles; one line each."""
    gap = line_h // 2
    # line 1: the phase on a coloured chip, then the trial time
    y = top
    phase_colour = _PHASE_COLOURS.get(state.phase, _OTHER_PHASE)
    phase_text = _fit(draw, state.phase or "-", font, width // 2)
    x = _chip(draw, left, y, phase_text, font, phase_colour, line_h)
    _text(draw, x + gap, y, line_h, f"t = {state.t_s:.1f} s", font, _TEXT)
    # line 2: the selected joint, highlighted red (Fig. 4.6)
    y += line_h
    x = _text(draw, left, y, line_h, "joint:", font, _DIM_TEXT) + gap
    if state.selected_joint is None:
        _text(draw, x, y, line_h, "-", font, _DIM_TEXT)
    else:
        _chip(draw, x, y, JOINT_NAMES[state.selected_joint], font, _SELECTED, line_h)
    # line 3: the last command and its probability as a percentage and a bar
    y += line_h
    x = _text(draw, left, y, line_h, "command:", font, _DIM_TEXT) + gap
    bar_w = width // 4
    command = _fit(draw, state.command or "-", font, left + width - x - bar_w - 5 * line_h)
    x = _text(draw, x, y, line_h, command, font, _TEXT) + gap
    if state.probability is not None:
        p = float(state.probability)
        x = _text(draw, x, y, line_h, f"{100 * p:.0f}%", font, _TEXT) + gap
        y0, y1 = y + line_h // 4, y + line_h - line_h // 4
        draw.rectangle((x, y0, x + bar_w, y1), outline=_DIM_TEXT)
        if p > 0:
            draw.rectangle((x, y0, x + round(p * bar_w), y1), fill=_BAR)
    # line 4: the status message
    y += line_h
    if state.message:
        _text(draw, left, y, line_h, _fit(draw, state.message, font, width), font, _MESSAGE)
    # line 5: the joint angles, the selected joint's in red
    y += line_h
    if state.joint_angles_deg is not None:
        x = _text(draw, left, y, line_h, "q (deg):", font, _DIM_TEXT) + gap
        for joint, angle in enumerate(state.joint_angles_deg, start=1):
            colour = _SELECTED if joint == state.selected_joint else _TEXT
            x = _text(draw, x, y, line_h, f"{joint}: {float(angle):.1f}", font, colour) + gap


def _chip(draw: ImageDraw.ImageDraw, x: int, y: int, text: str, font: ImageFont.ImageFont,
          colour: tuple[int, int, int], line_h: int) -> int:
    """``text`` in white on a filled box of ``colour``; returns the box's right edge."""
    pad = line_h // 4
    text_w = _text_width(draw, text, font)
    draw.rectangle((x, y + 1, x + text_w + 2 * pad, y + line_h - 2), fill=colour)
    _text(draw, x + pad, y, line_h, text, font, (255, 255, 255))
    return x + text_w + 2 * pad


def _text(draw: ImageDraw.ImageDraw, x: int, y: int, line_h: int, text: str,
          font: ImageFont.ImageFont, colour: tuple[int, int, int]) -> int:
    """Draw ``text`` vertically centred in the line starting at ``y``; returns its right
    edge."""
    text = _drawable(text, font)
    left, top, right, bottom = draw.textbbox((0, 0), text, font=font)
    ref_top, ref_bottom = draw.textbbox((0, 0), "Ag", font=font)[1::2]
    offset = (line_h - (ref_bottom - ref_top)) // 2 - ref_top
    draw.text((x, y + offset), text, font=font, fill=colour)
    return x + right


def _fit(draw: ImageDraw.ImageDraw, text: str, font: ImageFont.ImageFont, max_w: int) -> str:
    """``text`` shortened with "..." to at most ``max_w`` pixels."""
    if _text_width(draw, text, font) <= max_w:
        return text
    while text and _text_width(draw, text + "...", font) > max_w:
        text = text[:-1]
    return text + "..."


def _text_width(draw: ImageDraw.ImageDraw, text: str, font: ImageFont.ImageFont) -> int:
    return int(draw.textbbox((0, 0), _drawable(text, font), font=font)[2])


def _drawable(text: str, font: ImageFont.ImageFont) -> str:
    """Pillow's bitmap fallback font draws Latin-1 only; replace other characters."""
    if isinstance(font, ImageFont.FreeTypeFont):
        return text
    return text.encode("latin-1", errors="replace").decode("latin-1")


def _disc(draw: ImageDraw.ImageDraw, x: float, y: float, r: float,
          fill: tuple[int, int, int], outline: tuple[int, int, int] | None = None) -> None:
    draw.ellipse((x - r, y - r, x + r, y + r), fill=fill, outline=outline)


def _dotted_line(draw: ImageDraw.ImageDraw, p0: Point, p1: Point,
                 colour: tuple[int, int, int], width: int, dash: int) -> None:
    """A line from ``p0`` to ``p1`` drawn as dashes of ``dash`` pixels with equal gaps."""
    length = math.hypot(p1[0] - p0[0], p1[1] - p0[1])
    n = max(1, int(length // dash))
    for k in range(0, n, 2):
        a, b = k / n, min(k + 1, n) / n
        draw.line((p0[0] + a * (p1[0] - p0[0]), p0[1] + a * (p1[1] - p0[1]),
                   p0[0] + b * (p1[0] - p0[0]), p0[1] + b * (p1[1] - p0[1])),
                  fill=colour, width=width)


def _scaled(point: Sequence[float], sx: float, sy: float) -> Point:
    """A pixel (u, v) of an image moved to the image scaled by (``sx``, ``sy``), pixel centres
    kept on pixel centres."""
    return (float(point[0]) + 0.5) * sx - 0.5, (float(point[1]) + 0.5) * sy - 0.5


def _resized(rgb: np.ndarray, width: int, height: int) -> Image.Image:
    image = Image.fromarray(np.ascontiguousarray(rgb))
    if image.size == (width, height):
        return image
    return image.resize((width, height), Image.Resampling.BILINEAR)


@lru_cache(maxsize=8)
def _font(size: int) -> ImageFont.ImageFont:
    """Pillow's default font at ``size`` points; its fixed-size bitmap font where FreeType
    is missing (ImportError) or Pillow predates sized default fonts, 10.1 (TypeError)."""
    try:
        return ImageFont.load_default(size=size)
    except (ImportError, TypeError):
        return ImageFont.load_default()


def _line_height(font: ImageFont.ImageFont) -> int:
    top, bottom = font.getbbox("Ag")[1::2]
    return int(round(1.6 * (bottom - top))) + 2


def _pad_even(frame: np.ndarray) -> np.ndarray:
    """``frame`` with a black column/row appended where its width/height is odd (yuv420p
    stores colour per 2 x 2 block)."""
    h, w = frame.shape[:2]
    if h % 2 == 0 and w % 2 == 0:
        return frame
    return np.pad(frame, ((0, h % 2), (0, w % 2), (0, 0)))


# --- validation ----------------------------------------------------------------------------


def _check_rgb(name: str, array: Any) -> None:
    if not isinstance(array, np.ndarray) or array.ndim != 3 or array.shape[2] != 3 \
            or array.dtype != np.uint8 or array.shape[0] < 1 or array.shape[1] < 1:
        got = (f"shape {array.shape}, dtype {array.dtype}" if isinstance(array, np.ndarray)
               else type(array).__name__)
        raise ValueError(f"{name} must be an (H, W, 3) uint8 array, got {got}")


def _check_finite(name: str, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float | np.number) \
            or not math.isfinite(float(value)):
        raise ValueError(f"{name} must be a finite number, got {value!r}")


def _check_points(name: str, points: Any) -> None:
    for i, point in enumerate(points):
        if not isinstance(point, Sequence | np.ndarray) or len(point) != 2:
            raise ValueError(f"{name}[{i}] must be a (u, v) pair, got {point!r}")
        _check_finite(f"{name}[{i}]", point[0])
        _check_finite(f"{name}[{i}]", point[1])


def _check_index(name: str, index: Any, n: int) -> None:
    if index is None:
        return
    if isinstance(index, bool):
        raise ValueError(f"{name} must be an index into centroids or None, got {index!r}")
    try:
        i = operator.index(index)
    except TypeError:
        raise ValueError(f"{name} must be an index into centroids or None, "
                         f"got {index!r}") from None
    if not 0 <= i < n:
        raise ValueError(f"{name}={i} is out of range for {n} centroids")
