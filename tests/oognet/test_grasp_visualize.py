"""Scene drawing: the view follows the boxes it is told to frame."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from oognet.data.visualize import draw_scene


def _limits(**kwargs) -> tuple[tuple[float, float], tuple[float, float]]:
    ax = Figure().subplots()
    draw_scene(ax, np.zeros((100, 200, 3), np.uint8), labels=["a"], grasps=np.zeros((0, 5)),
               grasp_object=np.zeros(0, int), **kwargs)
    return ax.get_xlim(), ax.get_ylim()


def test_view_frames_view_boxes_not_the_drawn_ones() -> None:
    drawn = np.array([[150.0, 60.0, 170.0, 80.0]])
    gt = np.array([[20.0, 10.0, 60.0, 40.0]])
    assert _limits(boxes=drawn, zoom_margin_px=5.0) == ((145.0, 175.0), (85.0, 55.0))
    # the ground-truth frame, clipped at the image border
    assert _limits(boxes=drawn, zoom_margin_px=15.0, view_boxes=gt) == ((5.0, 75.0), (55.0, 0.0))
