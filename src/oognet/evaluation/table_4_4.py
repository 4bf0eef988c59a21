"""One run of Table 4.4 (thesis 4.7.3): OOGNet against Faster R-CNN + dense grasp models on
the multi-object grasp dataset, every model trained on one budget (or loaded from the
checkpoint cache), scored with mAPg on the held-out 20 % and timed one image at a time.

Same data for all: the seeded 4:1 split of 4.6.3; the baselines train on exactly the images
OOGNet trains on (its training split minus the validation share it selects checkpoints with,
capped by ``data.max_train_images``), with the same augmentation (4.6.2), batch size and
number of passes over the data (OOGNet's RPN + end-to-end epochs), hence the same number of
optimiser steps. Faster R-CNN trains with OOGNet's optimiser and schedule
(``model.optimizer``), GR-ConvNet and FCGN with Adam (GR-ConvNet's optimiser). Several
learning rates of Faster R-CNN or OOGNet are each trained, the best on OOGNet's validation
images kept (:mod:`oognet.evaluation.rate_selection`), never chosen on the test images. One
Faster R-CNN serves every combined row; each detected object takes the grasp of score > 0.25
whose centre is nearest its box centre (:mod:`oognet.baselines.association`). GR-ConvNet uses
the class-balanced form of its loss unless ``grconvnet_loss="paper"`` (with the paper's pixel
mean it predicts no grasp at all on these scenes). OOGNet keeps its best epoch by validation
mAPg, the baselines their last epoch. In the CPU profile both FCGN backbones are ResNet-18, so
the ResNet-50 and ResNet-101 rows of one modality are one model, trained, scored and timed
once (:func:`oognet.evaluation.profiles.model_key`).

Frames per second (:func:`bcirun.timing.time_calls`, ``1000 / median ms``): single images,
after warm-up, from the decoded uint8 images in memory to the evaluator's predictions;
reading and decoding image files is not timed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np
import torch

from bcirun.files import atomic_write, atomic_write_text
from bcirun.provenance import code_version, cpu_model, package_versions
from bcirun.tables import write_csv, write_json
from bcirun.timing import Timing, time_calls
from oognet.baselines.association import GRASP_SCORE_THRESHOLD
from oognet.data.dataset import Sample
from oognet.data.visualize import save_figure
from oognet.evaluation.checkpoint_cache import Trained
from oognet.evaluation.dataset_hash import file_sha256, images_sha256
from oognet.evaluation.inference import combined_infer, held_out_samples, oognet_infer
from oognet.evaluation.profiles import ROWS, TableRow, model_key
from oognet.evaluation.rate_selection import pct, rate_note
from oognet.evaluation.table_4_4_report import (
    angle_error_figure,
    detections_per_image,
    figure_panels,
    markdown,
    median_angle_error,
    top1_outcome_shares,
)
from oognet.evaluation.table_4_4_setup import Options, Run, prepare
from oognet.evaluation.table_4_4_training import networks_run, train_models
from oognet.metrics.mapg import GraspEvaluation, Predictions, evaluate
from oognet.training.grasp import ground_truth_of


@dataclass
class Scored:
    """One distinct model on the test images: its mAPg report, timing and predictions."""

    evaluation: GraspEvaluation
    timing: Timing
    predictions: list[Predictions]


def score_models(run: Run, rows: Sequence[TableRow], trained: dict[str, Trained],
                 samples: Sequence[Sample]) -> dict[str, Scored]:
    """mAPg report, timing and predictions of every distinct model on the test samples."""
    gts = [ground_truth_of(s) for s in samples]
    scored = {}
    for r in rows:
        key = model_key(r, run.profile)
        if key in scored:
            continue
        infer = (oognet_infer(trained[key].model, run.device) if r.kind == "oognet" else
                 combined_infer(trained["detector"].model, trained[key].model, r.modality,
                                run.profile.input_size))
        preds = [infer(s) for s in samples]
        timing = time_calls(infer, samples[:run.profile.fps_images],
                            warmup=run.profile.fps_warmup, device=run.device)
        scored[key] = Scored(evaluate(gts, preds), timing, preds)
    return scored


@dataclass
class Table44:
    """The outcome of one run: its rows, Markdown, figures and settings record."""

    run: Run
    rows: list[dict[str, Any]]
    table: str
    panels: list[dict]
    panel_columns: int
    angle_errors: dict[str, np.ndarray]
    settings: dict[str, Any]

    def write(self) -> Path:
        """``table_4_4.csv``, ``table_4_4.md``, ``predictions.png``, ``angle_errors.png`` and
        ``settings.json`` into the run folder, each atomically; returns the folder."""
        out = self.run.out
        out.mkdir(parents=True, exist_ok=True)
        write_csv(out / "table_4_4.csv", self.rows)
        atomic_write_text(out / "table_4_4.md", "# Table 4.4 (thesis 4.7.3)\n\n" + self.table)
        atomic_write(out / "predictions.png",
                     lambda p: save_figure(self.panels, str(p), cols=self.panel_columns))
        fig = angle_error_figure(self.angle_errors)
        atomic_write(out / "angle_errors.png", lambda p: fig.savefig(p, dpi=120))
        write_json(out / "settings.json",
                   {**self.settings, "finished": datetime.now().isoformat(timespec="seconds")})
        return out


def table_4_4(options: Options) -> Table44:
    """Prepare, train (or load), score and time every selected row of Table 4.4.

    Parameters
    ----------
    options : Options
        The run's settings (``scripts/table_4_4.py``'s options).

    Returns
    -------
    Table44
        Rows, Markdown, figures and the settings record; :meth:`Table44.write` saves them.
    """
    torch.set_num_threads(options.num_threads)
    run = prepare(options)
    print(run.budget)
    selected = [r for r in ROWS if r.key in options.rows]
    trained, oognet, selection = train_models(run, selected)
    samples = held_out_samples(run.test_set)
    scored = score_models(run, selected, trained, samples)

    rows = []
    for r in selected:
        key = model_key(r, run.profile)
        s = scored[key]
        detector_s = trained["detector"].train_s if r.kind != "oognet" else 0.0
        rows.append({"algorithm": r.name, "key": r.key, "mapg": pct(s.evaluation.mapg),
                     "thesis_mapg": r.thesis_mapg, "fps": round(s.timing.fps, 2),
                     "fps_runs": s.timing.runs, "fps_warmup": s.timing.warmup,
                     "fps_threads": s.timing.threads, "thesis_fps": r.thesis_fps,
                     "detections_per_image": detections_per_image(s.predictions),
                     "box_ap50": pct(s.evaluation.detection_ap50),
                     "box_map": pct(s.evaluation.detection_map),
                     "top1_grasp": pct(s.evaluation.top1_grasp_success),
                     **top1_outcome_shares(s.evaluation),
                     "top1_angle_error_median": median_angle_error(s.evaluation),
                     "networks": networks_run(r, run, trained),
                     "train_s": round(trained[key].train_s + detector_s, 1),
                     "loaded": trained[key].loaded, "n_test": len(samples),
                     "input_size": run.profile.input_size, "device": run.device})
    table = markdown(rows, run.budget + rate_note("Faster R-CNN", selection)
                     + rate_note("OOGNet", oognet and oognet.selection))
    shown = samples[:run.profile.figure_scenes]
    titles: dict[str, str] = {}
    for r in selected:
        titles.setdefault(model_key(r, run.profile),
                          f"{networks_run(r, run, trained)} ({r.modality.upper()})")
    panels = figure_panels(shown, dict(enumerate(run.class_names, start=1)),
                           {k: scored[k].predictions[:len(shown)] for k in titles}, titles)
    settings = {
        "command": options.command,
        "started": run.started.isoformat(timespec="seconds"),
        "finished": None,  # set by Table44.write
        "profile": options.profile_name,
        "profile_settings": asdict(run.profile), "seed": options.seed, "dataset": str(run.root),
        "classes": run.class_names, "train_ids": list(run.train_set.image_ids),
        "test_ids": list(run.test_set.image_ids), "epochs": run.epochs,
        "batch_size": run.batch_size, "optimizer_steps": run.steps,
        "augmentation": None if run.cfg.data.augment is None else dict(run.cfg.data.augment),
        "pretrained": run.pretrained, "grasp_score_threshold": GRASP_SCORE_THRESHOLD,
        "oognet_overrides": oognet.overrides if oognet else run.overrides,
        "oognet_run": oognet and oognet.row, "oognet_lr": oognet and oognet.selection,
        "checkpoint_dir": str(run.ckpt_dir), "device": run.device,
        "detector_lr": selection,
        "num_threads": options.num_threads,
        "fps": {"images": min(run.profile.fps_images, len(samples)),
                "warmup": run.profile.fps_warmup, "batch": 1,
                "statistic": "1000 / median ms per image (bcirun.timing.time_calls)"},
        "train_loss": {k: t.history for k, t in trained.items()},
        "versions": package_versions(), "machine": cpu_model(), "code": code_version(),
        "dataset_sha256": file_sha256(run.root / "annotations.json"),
        "images_sha256": images_sha256(run.root), "budget": run.budget,
        "arguments": {k: v for k, v in asdict(options).items() if k != "command"},
    }
    return Table44(run, rows, table, panels, len(titles) + 1,
                   {t: scored[k].evaluation.top1_angle_errors_deg for k, t in titles.items()},
                   settings)
