"""A picture of a trial: the frames its camera took (with the target's rectangle drawn on the
look-down view, opening edges cyan and plates magenta) and, when recorded, the fixed
observer's views, four panels a row."""

from __future__ import annotations

import os
from pathlib import Path

from bcirun.files import atomic_write
from oognet.metrics.rectangle import grasp_corners
from system.grasping.trial import TrialResult

PANELS_PER_ROW = 4


def write_frame_strip(result: TrialResult, path: str | os.PathLike[str],
                      title: str | None = None) -> Path:
    """Write a PNG strip of ``result``'s camera frames and observer views to ``path``
    (atomically); the title says how the trial ended."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [(f"camera: {name}", frame.rgb) for name, frame in result.frames]
    panels += [(f"observer: {name}", rgb) for name, rgb in result.views]
    if not panels:
        raise ValueError("the trial took no frames")
    cols = min(len(panels), PANELS_PER_ROW)
    rows = -(-len(panels) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.7 * rows + 0.4),
                             squeeze=False)
    for ax in axes.flat[len(panels):]:
        ax.set_axis_off()
    for ax, (name, rgb) in zip(axes.flat, panels, strict=False):  # spare axes stay blank
        ax.imshow(rgb)
        ax.set_title(name, fontsize=8)
        ax.set_axis_off()
        if name == "camera: look-down view" and result.grasp is not None:
            c = grasp_corners(result.grasp)[0] - 0.5  # continuous -> index coordinates
            for a, b, style in ((0, 1, "c-"), (2, 3, "c-"), (1, 2, "m-"), (3, 0, "m-")):
                ax.plot(c[[a, b], 0], c[[a, b], 1], style, lw=1.2)  # opening cyan, plates magenta
    outcome = "success" if result.success else f"failure: {result.reason}"
    fig.suptitle(title or f"{result.layout}, target {result.target_class}: {outcome}",
                 fontsize=10)
    fig.tight_layout()

    def write(tmp: Path) -> None:
        fig.savefig(tmp, dpi=90)

    try:
        return atomic_write(path, write)
    finally:
        plt.close(fig)
