"""Whether OOGNet's fast inference path changes what a trained model finds: the mAPg (4.7.3)
of one checkpoint on its test split through the eager model, the float32 fast path and the
bfloat16 fast path (:func:`oognet.model.inference.optimise_for_inference`).

The float32 fast path computes the eager outputs up to float rounding, so its mAPg must equal
the eager one; bfloat16 rounds the heavy parts' activations to 8 significant bits, and this
comparison is what says whether that costs accuracy. The test split is the datamodule's
(:func:`oognet.data.datamodule.split_image_ids`: the seeded 4:1 split of 4.6.3), so a
checkpoint of ``train.py experiment=oognet*`` is scored on the images it never trained on
when ``seed`` and ``train_fraction`` are the run's ``seed`` and ``data.train_fraction``.
"""

from __future__ import annotations

import os
from typing import Any

from bcirun.tables import markdown_table
from oognet.data.datamodule import split_image_ids
from oognet.data.dataset import GraspDataset
from oognet.data.format import load_annotations
from oognet.evaluation.inference import held_out_samples, validation_mapg
from oognet.model.export import load_oognet
from oognet.model.inference import optimise_for_inference

# Key -> (name, optimise_for_inference options; None: the eager model)
PATHS: dict[str, tuple[str, dict[str, Any] | None]] = {
    "eager": ("eager", None),
    "fast_float32": ("fast path, float32", {}),
    "fast_bfloat16": ("fast path, bfloat16", {"precision": "bfloat16"}),
}


def fast_path_mapg(checkpoint: str | os.PathLike[str], dataset: str | os.PathLike[str],
                   seed: int = 0, train_fraction: float = 0.8) -> list[dict[str, Any]]:
    """mAPg of ``checkpoint`` (a run's ``oognet.pt``) on the test split of ``dataset`` through
    each of :data:`PATHS`.

    Parameters
    ----------
    checkpoint : str or PathLike
        Saved by :func:`oognet.model.export.save_oognet`.
    dataset : str or PathLike
        A grasp dataset folder (:class:`oognet.data.dataset.GraspDataset`).
    seed, train_fraction : int, float
        The split's seed and training share (the run's ``seed``, ``data.train_fraction``).

    Returns
    -------
    list of dict
        One row per path: ``key``, ``path`` (its name), ``mapg_pct`` (%, 2 decimals),
        ``test_images``.
    """
    ids = [im["id"] for im in load_annotations(dataset)["images"]]
    _, test_ids = split_image_ids(ids, seed, train_fraction)
    samples = held_out_samples(GraspDataset(dataset, test_ids))
    eager = load_oognet(checkpoint)  # in eval mode
    rows = []
    for key, (name, options) in PATHS.items():
        model = eager if options is None else optimise_for_inference(eager, **options)
        mapg = validation_mapg(model, samples, "cpu")
        rows.append({"key": key, "path": name, "mapg_pct": round(100 * mapg, 2),
                     "test_images": len(samples)})
    return rows


def mapg_report(rows: list[dict[str, Any]]) -> tuple[str, list[str]]:
    """Rows of :func:`fast_path_mapg` as Markdown, and one ``mapg_<key>: <%> %`` line each."""
    table = markdown_table(["path", "mAPg (%)", "test images"],
                           [[r["path"], r["mapg_pct"], r["test_images"]] for r in rows]) + "\n"
    return table, [f"mapg_{r['key']}: {r['mapg_pct']} %" for r in rows]
