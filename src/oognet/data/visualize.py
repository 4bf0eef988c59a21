"""Pictures of annotated or predicted scenes: boxes, masks and grasp rectangles (as in the
thesis' Figs. 4.13-4.28). Grasp rectangles are drawn with the plate edges (the two sides the
jaws close from) thick and the opening edges thin."""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from oognet.metrics.rectangle import grasp_corners


def draw_scene(ax: Axes, rgb: np.ndarray, boxes: np.ndarray, labels: Sequence[str],
               grasps: np.ndarray, grasp_object: np.ndarray,
               masks: np.ndarray | None = None, zoom_margin_px: float | None = 40.0,
               view_boxes: np.ndarray | None = None) -> None:
    """Draw one image with its objects; colours tie each grasp to its object's box.

    ``zoom_margin_px``: show only the extent of ``view_boxes`` (default ``boxes``; pass the
    ground truth to frame a scene alike in every panel) plus this margin (``None``: whole
    image).
    """
    ax.imshow(rgb)
    colours = matplotlib.colormaps["tab10"](np.arange(max(len(boxes), 1)) % 10)
    if masks is not None and len(masks):
        overlay = np.zeros((*rgb.shape[:2], 4))
        for k, m in enumerate(masks):
            overlay[m.astype(bool)] = [*colours[k][:3], 0.35]
        ax.imshow(overlay)
    for k, (b, name) in enumerate(zip(boxes, labels, strict=True)):
        ax.add_patch(Rectangle((b[0], b[1]), b[2] - b[0], b[3] - b[1], fill=False,
                                   ec=colours[k], lw=1.5))
        ax.text(b[0], b[1] - 2, name, color="white", fontsize=6,
                bbox={"fc": colours[k], "ec": "none", "pad": 1})
    if len(grasps):
        for c, k in zip(grasp_corners(grasps), grasp_object, strict=True):
            col = colours[int(k)]
            for a, b, lw in ((0, 1, 0.8), (1, 2, 2.2), (2, 3, 0.8), (3, 0, 2.2)):
                ax.plot(*np.stack([c[a], c[b]]).T, color=col, lw=lw)
    view = boxes if view_boxes is None else view_boxes
    if zoom_margin_px is not None and len(view):
        lo = np.maximum(np.min(view[:, :2], axis=0) - zoom_margin_px, 0)
        hi = np.minimum(np.max(view[:, 2:], axis=0) + zoom_margin_px, rgb.shape[1::-1])
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(hi[1], lo[1])
    ax.set_axis_off()


def save_figure(panels: list[dict], path: str, cols: int = 2) -> None:
    """Save several :func:`draw_scene` panels (dicts of its keyword arguments) in a grid.

    Uses a bare :class:`~matplotlib.figure.Figure`, so pyplot's global state is untouched.
    """
    rows = -(-len(panels) // cols)
    fig = Figure(figsize=(5 * cols, 3.9 * rows))
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax in axes.flat[len(panels):]:
        ax.set_axis_off()
    for ax, panel in zip(axes.flat, panels, strict=False):
        kwargs = dict(panel)
        title = kwargs.pop("title", None)
        draw_scene(ax, **kwargs)
        if title:
            ax.set_title(title, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
