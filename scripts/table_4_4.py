"""Thesis Table 4.4 (4.7.3): OOGNet against Faster R-CNN + dense grasp models on the
multi-object grasp dataset: mAPg and frames per second, ours beside the thesis'.

    python scripts/table_4_4.py                                    # CPU profile
    python scripts/table_4_4.py --root data/grasp_sim --checkpoint-dir outputs/table_4_4/ckpt
    python scripts/table_4_4.py --profile full --weights-dir data/weights   # thesis sizes, GPU
    python scripts/table_4_4.py --tiny                             # wiring check, < 1 min

Rows: Faster R-CNN (RGB) + GR-ConvNet (RGB-D); Faster R-CNN (RGB) + FCGN with ResNet-50 and
ResNet-101 on RGB and on RGD; OOGNet (RGB-D, ``oognet.training.run_grasp_experiment``). One
Faster R-CNN serves every combined row; each detected object takes the grasp of score > 0.25
whose centre is nearest its box centre (``oognet.baselines.association``, 4.7.3).

Same data for all: the seeded 4:1 split of 4.6.3; the baselines train on exactly the images
OOGNet trains on (its training split minus the validation share it selects checkpoints
with, capped by ``data.max_train_images``), with the same augmentation (4.6.2), batch size
and number of passes over the data (OOGNet's RPN epochs + end-to-end epochs), hence the same
number of optimiser steps. Faster R-CNN trains with OOGNet's optimiser and schedule
(``model.optimizer``), GR-ConvNet and FCGN with Adam at 1e-3 (GR-ConvNet's optimiser).
``--detector-lr A B ...`` gives Faster R-CNN learning rates of its own: each is trained and
the one with the best box AP50 on OOGNet's validation images is kept (never the test images),
so that a recipe tuned for OOGNet does not handicap the baseline. ``--oognet-lr A B ...``
does the same for OOGNet (``model.optimizer.lr``): one run per rate, the one whose kept
checkpoint has the best mAPg on the same validation images is scored.
GR-ConvNet uses the class-balanced form of its loss unless ``--grconvnet-loss paper``: with
the paper's pixel mean it predicts no grasp at all on our scenes (see its module).
OOGNet keeps its best epoch by validation mAPg (``oognet.training``); the baselines keep
their last epoch. Every row is scored with mAPg (4.7.3) on the held-out 20 %.

Frames per second: single images, after warm-up, on the same machine and at the same input
size for all (``--profile``), from the decoded uint8 images in memory to the evaluator's
predictions: pre-processing (scaling, letterbox), the network(s), post-processing (peaks or
NMS, association) and the copy of the results to the CPU. Reading and decoding image files
is not timed.

Profiles: ``cpu`` (ResNet-18 variants of every network, 128 px inputs, random starts,
``oognet_cpu``'s recipe on 128 images x 8 epochs), ``full`` (thesis sizes: ResNet-50/101,
224 px, ImageNet weights from ``--weights-dir``, the ``oognet`` budget; for a GPU) and
``--tiny`` (2 training images, 1 + 1 epochs, tiny widths). ``--input-size S`` puts every
model of a profile at ``S`` px (e.g. the CPU profile at 4.4.1's 224 px). In the CPU profile
both FCGN backbones are ResNet-18, so the ResNet-50 and ResNet-101 rows of one modality are
the same model (trained, scored and timed once).

Writes into ``--out`` (default ``outputs/table_4_4/<date_time>``): ``table_4_4.csv``,
``table_4_4.md``, ``settings.json`` (seed, profile, budget, image ids, package versions, CPU
and its vector kernels, the code's commit, SHA-256s of the annotations and of the images),
``predictions.png`` (a few held-out scenes per model), ``angle_errors.png`` (per model, the
orientation errors of the top-1 grasps that overlap a rectangle of their object), ``oognet/``
(OOGNet's run folder; ``oognet_lr<rate>/``, one per rate, with several ``--oognet-lr``)
and, unless ``--checkpoint-dir`` names another folder, ``checkpoints/``. A checkpoint there
is loaded instead of training when it was trained with the same settings; otherwise the
script stops and names it.
"""

from __future__ import annotations

import argparse
import hashlib
import importlib.metadata
import json
import math
import os
import platform
import shutil
import sys
import tempfile
import textwrap
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np
import torch
from matplotlib.figure import Figure
from torch import nn

from eegnets.config import compose_run_config
from oognet.baselines.association import GRASP_SCORE_THRESHOLD, associate
from oognet.baselines.common import RESNET_WEIGHT_FILES, predict_grasps, train_grasp_model
from oognet.baselines.detector import detect, faster_rcnn, train_detector
from oognet.baselines.fcgn import FCGN
from oognet.baselines.grconvnet import GRConvNet
from oognet.curves import epoch_mean_losses
from oognet.data.dataset import GraspDataset, Sample
from oognet.data.visualize import save_figure
from oognet.metrics.mapg import GraspEvaluation, Predictions, coco_detection_map, evaluate
from oognet.metrics.rectangle import ANGLE_TOLERANCE_RAD, GRASP_OUTCOMES
from oognet.model import load_oognet
from oognet.provenance import code_version
from oognet.training import (
    atomic_write,
    atomic_write_text,
    build_datamodule,
    ground_truth_of,
    predictions_of,
    run_grasp_experiment,
    write_csv,
)

ROOT = Path(__file__).resolve().parents[1]
OOGNET_LR = "model.optimizer.lr"  # the Hydra key --oognet-lr sets
# Validation scores a learning rate is chosen by: record field -> what it holds (select_rate).
VALIDATION_METRICS = {"val_box_ap50": "box AP50", "val_mapg": "mAPg"}
FIGURE_SCORE = 0.5  # detections drawn in predictions.png
FIGURE_FALLBACK = 3  # drawn instead when none reaches FIGURE_SCORE
OUTCOMES = (*GRASP_OUTCOMES, "undetected")  # columns top1_<outcome> (oognet.metrics.mapg)


@dataclass(frozen=True)
class TableRow:
    """One row of Table 4.4 and the thesis' (mAPg %, fps) for it."""

    key: str
    name: str
    kind: str  # "grconvnet" | "fcgn" | "oognet"
    modality: str
    thesis_mapg: float
    thesis_fps: float
    fcgn_backbone: str | None = None  # the thesis' FCGN backbone


ROWS = (
    TableRow("grconvnet_rgbd", "Faster-RCNN (RGB) + GR-ConvNet (RGB-D)", "grconvnet", "rgbd",
             72.1, 46.9),
    TableRow("fcgn50_rgb", "Faster-RCNN (RGB) + (ResNet-50) FCGN (RGB)", "fcgn", "rgb",
             64.5, 11.9, "resnet50"),
    TableRow("fcgn50_rgd", "Faster-RCNN (RGB) + (ResNet-50) FCGN (RGD)", "fcgn", "rgd",
             63.3, 11.9, "resnet50"),
    TableRow("fcgn101_rgb", "Faster-RCNN (RGB) + (ResNet-101) FCGN (RGB)", "fcgn", "rgb",
             69.5, 10.2, "resnet101"),
    TableRow("fcgn101_rgd", "Faster-RCNN (RGB) + (ResNet-101) FCGN (RGD)", "fcgn", "rgd",
             68.2, 10.2, "resnet101"),
    TableRow("oognet", "OOGNet (RGB-D)", "oognet", "rgbd", 80.4, 11.1),
)


@dataclass(frozen=True)
class Profile:
    """Sizes of one run of the table; the training budget itself comes from OOGNet's config."""

    oognet_experiment: str
    oognet_overrides: tuple[str, ...]
    input_size: int  # px, square input of the dense grasp models
    detector_backbone: str
    grasp_lr: float  # Adam, GR-ConvNet and FCGN
    grconvnet_channels: int  # base width c (paper: 32)
    fcgn_backbones: dict[str, str]  # thesis backbone -> the one run
    pretrained: bool  # ImageNet weights for every ResNet
    n_images: int  # images rendered when no dataset is given
    fps_images: int
    fps_warmup: int
    figure_scenes: int
    detector_overrides: dict[str, Any] = field(default_factory=dict)


PROFILES = {
    # oognet_cpu's recipe on a smaller budget (128 images x 8 epochs), so that all six models
    # train in about half an hour on 2 free cores.
    "cpu": Profile("oognet_cpu", ("data.max_train_images=128", "model.epochs.rpn=1",
                                  "model.epochs.end_to_end=7"), 128, "resnet18", 1e-3, 16,
                   {"resnet50": "resnet18", "resnet101": "resnet18"}, False, 200, 20, 3, 3),
    "full": Profile("oognet", (), 224, "resnet50", 1e-3, 32,
                    {"resnet50": "resnet50", "resnet101": "resnet101"}, True, 784, 100, 10, 4),
    "tiny": Profile("oognet_cpu", ("++model.profile.min_size=64", "++model.profile.max_size=96",
                                   "++model.profile.rois_per_image=32", "data.batch_size=2",
                                   "data.max_train_images=2", "data.val_fraction=0.25",
                                   "data.num_workers=0", "model.epochs.rpn=1",
                                   "model.epochs.end_to_end=1"),
                    64, "resnet18", 1e-3, 4,
                    {"resnet50": "resnet18", "resnet101": "resnet18"}, False, 6, 1, 1, 1,
                    {"min_size": 64, "max_size": 96}),
}


@dataclass
class Trained:
    """A model ready to score, how long it trained and whether it came from a checkpoint."""

    model: nn.Module
    train_s: float
    loaded: bool
    history: list[float]


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--profile", choices=("cpu", "full"), default="cpu")
    ap.add_argument("--tiny", action="store_true", help="a seconds-long wiring check")
    ap.add_argument("--root", type=Path, help="grasp dataset folder (default: data/grasp_sim "
                    "if present, else one rendered with oognet.sim)")
    ap.add_argument("--n-images", type=int, help="images to render when there is no dataset")
    ap.add_argument("--checkpoint-dir", type=Path, help="load trained models from here when "
                    "present, save new ones here (default: OUT/checkpoints)")
    ap.add_argument("--out", type=Path)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rows", nargs="+", choices=[r.key for r in ROWS],
                    default=[r.key for r in ROWS])
    ap.add_argument("--weights-dir", type=Path, default=ROOT / "data" / "weights",
                    help="torchvision ImageNet ResNet state dicts (e.g. resnet50-0676ba61.pth)")
    ap.add_argument("--pretrained", action=argparse.BooleanOptionalAction, default=None,
                    help="ImageNet weights from --weights-dir (default: the profile's)")
    ap.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    ap.add_argument("--num-threads", type=int, default=1,
                    help="torch CPU threads (default 1: on the shared 2-core machine two "
                         "threads ran 5-8x slower than one while other jobs ran)")
    ap.add_argument("--grconvnet-loss", choices=("balanced", "paper"), default="balanced",
                    help="GR-ConvNet's loss: the paper's pixel mean collapses to 'no grasp' on "
                         "our sparse targets (oognet.baselines.grconvnet); default balanced")
    ap.add_argument("--input-size", type=int,
                    help="shorter image side in px for every model (OOGNet, Faster R-CNN and "
                         "the dense grasp models' square input); default: the profile's "
                         "(cpu 128, full 224 as in 4.4.1). Anchors stay the profile's")
    ap.add_argument("--detector-lr", nargs="+", type=float, metavar="LR",
                    help="Faster R-CNN's learning rate(s), OOGNet's optimiser otherwise; of "
                         "several, the best by validation box AP50 is kept (default: "
                         "OOGNet's model.optimizer.lr)")
    ap.add_argument("--oognet-lr", nargs="+", type=float, metavar="LR",
                    help="OOGNet's learning rate(s) (model.optimizer.lr); of several, the run "
                         "with the best validation mAPg is kept. Faster R-CNN keeps the "
                         "config's rate unless --detector-lr (default: the config's)")
    ap.add_argument("--override", nargs="*", default=[],
                    help="extra Hydra overrides of OOGNet's config (the budget follows them)")
    ap.add_argument("--no-progress", action="store_true")
    return ap.parse_args(argv)


def with_input_size(profile: Profile, size: int | None) -> Profile:
    """``profile`` with every model's input at ``size`` px on the shorter side: OOGNet's and
    Faster R-CNN's ``min_size`` (``max_size`` 1.5x, which a 4:3 image never reaches) and the
    dense grasp models' square input. ``None`` keeps the profile."""
    if size is None:
        return profile
    if size < 32:
        raise ValueError(f"--input-size must be at least 32 px, got {size}")
    sizes = {"min_size": size, "max_size": math.ceil(1.5 * size)}
    return replace(profile, input_size=size,
                   oognet_overrides=(*profile.oognet_overrides,
                                     *(f"++model.profile.{k}={v}" for k, v in sizes.items())),
                   detector_overrides={**profile.detector_overrides, **sizes})


def resolve_root(args: argparse.Namespace, profile: Profile, out: Path) -> Path:
    """The dataset folder: ``--root``, else ``data/grasp_sim``, else one rendered here."""
    if args.root is not None:
        if not (args.root / "annotations.json").is_file():
            raise FileNotFoundError(f"--root {args.root}: no annotations.json there; render a "
                                    f"dataset with scripts/make_grasp_dataset.py --out "
                                    f"{args.root}, or leave --root out")
        return args.root
    default = ROOT / "data" / "grasp_sim"
    if not args.tiny and (default / "annotations.json").is_file():
        return default
    from oognet.sim.generate import generate_dataset

    n = args.n_images or profile.n_images
    root = out / "dataset" if args.tiny else ROOT / "data" / f"grasp_sim_{n}"
    if not (root / "annotations.json").is_file():
        print(f"rendering {n} scenes with oognet.sim into {root}")
        generate_dataset(root, n_images=n, seed=args.seed, progress=not args.no_progress)
    return root


def weights_file(args: argparse.Namespace, backbone: str) -> Path:
    """The local ImageNet state dict of ``backbone`` in ``--weights-dir``."""
    return args.weights_dir / RESNET_WEIGHT_FILES[backbone]


def oognet_overrides(args: argparse.Namespace, profile: Profile, root: Path,
                     pretrained: bool) -> list[str]:
    """Hydra overrides of OOGNet's run: experiment, data, seed, weights, device, user's."""
    out = [f"experiment={profile.oognet_experiment}", f"data.root={root}", f"seed={args.seed}",
           *profile.oognet_overrides]
    if pretrained:
        backbone = compose_run_config([f"experiment={profile.oognet_experiment}"],
                                      tempfile.gettempdir()).model.backbone
        out += ["model.pretrained=true", f"model.weights_path={weights_file(args, backbone)}"]
    else:
        out += ["model.pretrained=false"]
    if str(args.device).startswith("cuda"):
        out.append("trainer=gpu")
    if args.no_progress:
        out.append("trainer.enable_progress_bar=false")
    return [*out, *args.override]


def check_weight_files(args: argparse.Namespace, profile: Profile, rows: Sequence[TableRow],
                       oognet_backbone: str) -> None:
    """With ImageNet weights, every file the selected rows need must exist before anything
    trains; one error lists all that are missing."""
    needed = {oognet_backbone} if any(r.kind == "oognet" for r in rows) else set()
    if any(r.kind != "oognet" for r in rows):
        needed.add(profile.detector_backbone)
    needed |= {profile.fcgn_backbones[r.fcgn_backbone] for r in rows if r.kind == "fcgn"}
    missing = [str(weights_file(args, b)) for b in sorted(needed)
               if not weights_file(args, b).is_file()]
    if missing:
        raise FileNotFoundError(
            f"ImageNet weights not found: {', '.join(missing)}. Save torchvision's state dicts "
            f"there (torch.save(torchvision.models.resnet50(weights='IMAGENET1K_V1')"
            f".state_dict(), path) on a machine with internet access), point --weights-dir at "
            f"them, or pass --no-pretrained to train from random weights explicitly.")


def _plain(spec: dict[str, Any]) -> dict[str, Any]:
    """``spec`` as JSON would give it back (tuples -> lists), for comparisons."""
    return json.loads(json.dumps(spec))


def _check_spec(path: Path, stored: dict[str, Any], spec: dict[str, Any]) -> None:
    if stored != spec:
        diff = sorted(k for k in set(stored) | set(spec) if stored.get(k) != spec.get(k))
        raise ValueError(f"{path} was trained with other settings ({', '.join(diff)}); delete "
                         f"it or pass another --checkpoint-dir")


def load_or_train(path: Path, spec: dict[str, Any], build: Callable[[], nn.Module],
                  train: Callable[[nn.Module], list[float]], device: str) -> Trained:
    """The model of ``spec`` from the checkpoint at ``path``, or trained and saved there."""
    spec = _plain(spec)
    torch.manual_seed(spec["seed"])  # the initial weights
    model = build().to(device)
    if path.is_file():
        payload = torch.load(path, map_location=device, weights_only=True)
        _check_spec(path, payload["spec"], spec)
        model.load_state_dict(payload["state_dict"])
        print(f"loaded {path}")
        return Trained(model.eval(), payload["train_s"], True, payload["history"])
    start = time.perf_counter()
    history = train(model)
    train_s = time.perf_counter() - start
    payload = {"spec": spec, "state_dict": model.state_dict(), "history": history,
               "train_s": train_s}
    atomic_write(path, lambda p: torch.save(payload, p))
    return Trained(model.eval(), train_s, False, history)


def load_or_train_oognet(ckpt_dir: Path, name: str, spec: dict[str, Any], cfg: Any,
                         run_dir: Path, device: str) -> tuple[Trained, dict[str, Any] | None]:
    """OOGNet from ``ckpt_dir/<name>.pt`` (with its settings and per-epoch training loss in
    ``<name>.json``; files written before the loss was kept load with none), or trained by
    ``run_grasp_experiment`` in ``run_dir`` and copied there; with the run's metrics row."""
    spec = _plain(spec)
    path, meta_path = ckpt_dir / f"{name}.pt", ckpt_dir / f"{name}.json"
    if path.is_file() and meta_path.is_file():
        meta = json.loads(meta_path.read_text())
        _check_spec(path, meta["spec"], spec)
        print(f"loaded {path}")
        return Trained(load_oognet(path).to(device), meta["train_s"], True,
                       meta.get("history", [])), None
    result = run_grasp_experiment(cfg, run_dir)
    atomic_write(path, lambda p: shutil.copyfile(result.row["export"], p))
    history = epoch_mean_losses(run_dir / "logs")
    atomic_write_text(meta_path, json.dumps(
        {"spec": spec, "train_s": result.row["train_s"], "history": history}, indent=2))
    return Trained(load_oognet(path).to(device), result.row["train_s"], False,
                   history), result.row


def median_plate_height_frac(dataset: GraspDataset) -> float:
    """Median ground-truth plate height h over ``max(H, W)`` of the training images: GR-ConvNet's
    constant height (see :class:`oognet.baselines.grconvnet.GRConvNet`)."""
    fracs = []
    for i in range(len(dataset)):
        s = dataset.raw(i)
        fracs.append(s["target"]["grasps"][:, 3] / max(s["rgb"].shape[:2]))
    return float(np.median(np.concatenate(fracs)))


def synchronize(device: str) -> None:
    if str(device).startswith("cuda"):
        torch.cuda.synchronize()


def measure_fps(infer: Callable[[Sample], Predictions], samples: Sequence[Sample],
                warmup: int, device: str) -> float:
    """Images per second of ``infer`` one image at a time, after ``warmup`` images."""
    for s in samples[:warmup]:
        infer(s)
    synchronize(device)
    start = time.perf_counter()
    for s in samples:
        infer(s)
    synchronize(device)
    return len(samples) / (time.perf_counter() - start)


def combined_infer(detector: nn.Module, grasp_model: nn.Module, modality: str,
                   input_size: int) -> Callable[[Sample], Predictions]:
    """Faster R-CNN + a dense grasp model + the association of 4.7.3, for one sample."""
    def infer(sample: Sample) -> Predictions:
        det = detect(detector, [sample])[0]
        grasps, scores = predict_grasps(grasp_model, [sample], modality, input_size)[0]
        return associate(det["boxes"], det["labels"], det["scores"], grasps, scores)
    return infer


def oognet_infer(model: nn.Module, device: str) -> Callable[[Sample], Predictions]:
    """OOGNet on one sample (its own transform resizes to its input size)."""
    def infer(sample: Sample) -> Predictions:
        with torch.no_grad():
            det = model([sample["rgb"].to(device)], [sample["depth3"].to(device)])[0]
        return predictions_of(det)
    return infer


# Packages whose builds change the numbers of a seeded run (augmentation, networks, scoring).
PROVENANCE_PACKAGES = ("torch", "torchvision", "numpy", "scipy", "opencv-python-headless",
                       "pycocotools", "lightning")


def package_versions() -> dict[str, str]:
    """Python's and :data:`PROVENANCE_PACKAGES`' versions (``"absent"`` when not installed).
    A seeded run reproduces bit for bit on one machine, but not always across library builds
    or CPUs, so settings.json records both."""
    versions = {"python": platform.python_version()}
    for name in PROVENANCE_PACKAGES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = "absent"
    return versions


def cpu_model(cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    """The CPU's model name, family and model from ``cpuinfo`` (Linux; else what
    :mod:`platform` knows) and the vector instructions torch's CPU kernels use: one model name
    covers generations whose kernels sum in other orders (e.g. "AMD EPYC", AVX2 or AVX512)."""
    fields: dict[str, str] = {}
    if cpuinfo.is_file():
        for line in cpuinfo.read_text(errors="replace").splitlines():
            key, _, value = line.partition(":")
            fields.setdefault(key.strip(), value.strip())
    name = fields.get("model name") or platform.processor() or platform.machine()
    generation = (f"family {fields['cpu family']}, model {fields['model']}; "
                  if "cpu family" in fields and "model" in fields else "")
    return f"{name} ({generation}torch kernels {torch.backends.cpu.get_cpu_capability()})"


def images_sha256(root: Path) -> str:
    """One SHA-256 over the names and bytes of every file in the dataset's ``rgb/`` and
    ``depth/`` folders, in sorted order: whether two runs saw the same pixels, which the
    annotations' hash does not say."""
    digest = hashlib.sha256()
    for path in sorted(p for sub in ("rgb", "depth") for p in (root / sub).glob("*")
                       if p.is_file()):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(hashlib.sha256(path.read_bytes()).digest())
    return digest.hexdigest()


def file_sha256(path: Path) -> str:
    """Hex SHA-256 of a file: identifies the dataset's annotations a table was scored on."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _pct(x: float) -> float:
    return round(100 * x, 1) if math.isfinite(x) else float("nan")


def top1_outcome_shares(ev: GraspEvaluation) -> dict[str, float]:
    """``top1_<outcome>``: % of the test objects per top-1 grasp outcome (they sum to 100)."""
    total = sum(ev.top1_outcomes.values())
    return {f"top1_{o}": _pct(ev.top1_outcomes[o] / total if total else float("nan"))
            for o in OUTCOMES}


def detections_per_image(preds: Sequence[Predictions]) -> float:
    """Mean number of detections per test image: OOGNet runs its grasp branch once per
    detection left after NMS (4.4), so its time per frame grows with this count."""
    return round(float(np.mean([len(p.boxes) for p in preds])), 2) if preds else float("nan")


def median_angle_error(ev: GraspEvaluation) -> float:
    """Median orientation error (degrees) of the top-1 grasps that overlap a rectangle of
    their object (:func:`oognet.metrics.mapg.top1_angle_errors_deg`); NaN when none does."""
    errors = ev.top1_angle_errors_deg
    return round(float(np.median(errors)), 1) if errors.size else float("nan")


def markdown(rows: list[dict[str, Any]], budget: str) -> str:
    """Table 4.4 as Markdown, ours beside the thesis'."""
    lines = ["| Algorithm | mAPg (%) | thesis mAPg (%) | fps | thesis fps | detections / image "
             "| box AP50 (%) | top-1 grasp (%) | networks run | train (s) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['algorithm']} | {r['mapg']:.1f} | {r['thesis_mapg']:.1f} "
                     f"| {r['fps']:.1f} | {r['thesis_fps']:.1f} "
                     f"| {r['detections_per_image']:.1f} | {r['box_ap50']:.1f} "
                     f"| {r['top1_grasp']:.1f} | {r['networks']} | {r['train_s']:.0f} |")
    lines += ["", "Top-1 grasp of each test object (% of objects; its highest-scoring detection "
              "of its class with box IoU > 0.5, under the rectangle metric of 4.7.3):", "",
              "| Algorithm | correct | angle off (overlap ok) | overlap too small (angle ok) "
              "| both fail | no detection | median angle error (°) |",
              "|---|---|---|---|---|---|---|"]
    lines += [f"| {r['algorithm']} | " + " | ".join(f"{r[f'top1_{o}']:.1f}" for o in OUTCOMES)
              + f" | {r['top1_angle_error_median']:.1f} |" for r in rows]
    return ("\n".join(lines) + f"\n\n{budget} fps: single images incl. pre- and "
            f"post-processing; detections / image: mean over the test images, after NMS "
            f"(OOGNet runs its grasp branch once per detection); train (s): wall time, the "
            f"detector's included in the combined rows; median angle error: over the top-1 "
            f"grasps that overlap one of their object's rectangles (Jaccard > 0.25), the "
            f"orientation difference to the nearest of those in angle (under 30° = correct).\n")


def rate_note(name: str, selection: dict[str, Any] | None) -> str:
    """A sentence for the table's footnote on how model ``name``'s learning rate was set
    (``selection`` as ``select_rate`` records it)."""
    if selection is None:
        return ""
    key = next(k for k in VALIDATION_METRICS if k in selection)
    if selection[key] is None:
        return f" {name} learning rate {selection['lr']:g}."
    tried = ", ".join(f"{lr} ({v:.1f} %)" for lr, v in selection[key].items())
    return (f" {name} learning rate {selection['lr']:g}, the best validation "
            f"{VALIDATION_METRICS[key]} of {tried}.")


def figure_panels(samples: Sequence[Sample], names: dict[int, str],
                  preds: dict[str, list[Predictions]], titles: dict[str, str]) -> list[dict]:
    """Panels for :func:`oognet.data.visualize.save_figure`: per scene the ground truth, then
    each model's detections of score >= FIGURE_SCORE (or its best FIGURE_FALLBACK) with
    their grasps."""
    panels = []
    for k, s in enumerate(samples):
        rgb = s["rgb"].permute(1, 2, 0).numpy()
        t = s["target"]
        panels.append({"rgb": rgb, "boxes": t["boxes"].numpy(),
                       "labels": [names[int(c)] for c in t["labels"]],
                       "grasps": t["grasps"].numpy(), "grasp_object": t["grasp_object"].numpy(),
                       "view_boxes": t["boxes"].numpy(),
                       "title": f"image {s['image_id']}: ground truth"})
        for key, p in preds.items():
            keep = np.flatnonzero(p[k].scores >= FIGURE_SCORE)
            shown = f"score >= {FIGURE_SCORE}"
            if len(p[k].scores) == 0:
                shown = f"no object has a grasp of score > {GRASP_SCORE_THRESHOLD}"
            elif keep.size == 0:  # an untrained model: its best few, so that one sees them
                keep = np.argsort(-p[k].scores, kind="stable")[:FIGURE_FALLBACK]
                shown = f"best {keep.size}, all scores < {FIGURE_SCORE}"
            panels.append({"rgb": rgb, "boxes": p[k].boxes[keep],
                           "labels": [names.get(int(c), str(c)) for c in p[k].labels[keep]],
                           "grasps": p[k].grasps[keep], "grasp_object": np.arange(keep.size),
                           "view_boxes": t["boxes"].numpy(),  # the same view in every column
                           "title": f"{titles[key]} ({shown})"})
    return panels


def save_png_atomic(path: Path, draw: Callable[[str], None]) -> None:
    """``draw(tmp)`` writes a PNG into a temporary file beside ``path``, renamed over it."""
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix}")
    try:
        draw(str(tmp))
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def angle_error_figure(errors: dict[str, np.ndarray]) -> Figure:
    """One histogram per model of its top-1 orientation errors (degrees, 5° bins over
    [0, 90]) as % of that model's overlapping top-1 grasps, the 30° tolerance of 4.7.3 marked."""
    fig = Figure(figsize=(3.2 * len(errors), 2.8), layout="constrained")
    axes = fig.subplots(1, len(errors), sharey=True, squeeze=False)[0]
    tolerance = math.degrees(ANGLE_TOLERANCE_RAD)
    for ax, (title, e) in zip(axes, errors.items(), strict=True):
        weights = np.full(e.shape, 100.0 / e.size) if e.size else None
        ax.hist(e, bins=np.arange(0.0, 91.0, 5.0), weights=weights, color="tab:blue")
        ax.axvline(tolerance, color="tab:red", linestyle="--", linewidth=1)
        median = f"median {np.median(e):.1f}°" if e.size else "none overlaps"
        ax.set_title(f"{textwrap.fill(title, 36)}\nn = {e.size}, {median}", fontsize=8)
        ax.set_xlabel("orientation error (°)")
        ax.set_xlim(0, 90)
    axes[0].set_ylabel("% of top-1 grasps that overlap")
    return fig


@dataclass
class Run:
    """Everything one invocation fixed before training: options, data, the shared budget."""

    args: argparse.Namespace
    profile: Profile
    pretrained: bool
    out: Path
    ckpt_dir: Path
    root: Path
    overrides: list[str]
    cfg: Any  # OOGNet's composed run config
    train_set: GraspDataset
    val_set: GraspDataset  # OOGNet's checkpoint-selection images, for --detector/oognet-lr
    test_set: GraspDataset
    class_names: list[str]
    epochs: int
    batch_size: int
    steps: int
    budget: str

    @property
    def device(self) -> str:
        return str(self.args.device)

    @property
    def num_workers(self) -> int:
        """Loader processes, as OOGNet's data config has them (augmentation overlaps)."""
        return int(self.cfg.data.num_workers)

    @property
    def base_spec(self) -> dict[str, Any]:
        """What every checkpoint must share with this run to be reused."""
        return {"seed": self.args.seed, "root": str(self.root),
                "train_ids": list(self.train_set.image_ids), "epochs": self.epochs,
                "batch_size": self.batch_size}


def prepare(args: argparse.Namespace, started: datetime) -> Run:
    """Profile, dataset, OOGNet's config and the training budget every model gets."""
    profile = with_input_size(PROFILES["tiny" if args.tiny else args.profile], args.input_size)
    pretrained = profile.pretrained if args.pretrained is None else args.pretrained
    if args.oognet_lr and any(o.lstrip("+").startswith(f"{OOGNET_LR}=") for o in args.override):
        raise ValueError(f"--oognet-lr and --override {OOGNET_LR}=... both set OOGNet's "
                         f"learning rate; give one of them")
    out = args.out or ROOT / "outputs" / "table_4_4" / started.strftime("%Y-%m-%d_%H-%M-%S")
    root = resolve_root(args, profile, out)
    overrides = oognet_overrides(args, profile, root, pretrained)
    cfg = compose_run_config(overrides, out / "oognet")
    if pretrained:
        check_weight_files(args, profile, [r for r in ROWS if r.key in args.rows],
                           str(cfg.model.backbone))
    data = build_datamodule(cfg.data, cfg.seed)
    data.setup("fit")
    epochs = int(cfg.model.epochs.rpn) + int(cfg.model.epochs.end_to_end)
    batch_size = int(cfg.data.batch_size)
    n_train = len(data.train_set)
    steps = epochs * math.ceil(n_train / batch_size)
    budget = (f"Training budget of every model: the same {n_train} training images "
              f"(seed {args.seed}, augmentation {'on' if cfg.data.augment else 'off'}), "
              f"{epochs} epochs (OOGNet: {cfg.model.epochs.rpn} RPN + "
              f"{cfg.model.epochs.end_to_end} end-to-end), batch {batch_size}: {steps} "
              f"optimiser steps; {len(data.test_set)} held-out test images; profile "
              f"{'tiny' if args.tiny else args.profile}, {profile.input_size} px inputs, "
              f"{'ImageNet' if pretrained else 'random'} initialisation, device {args.device}.")
    return Run(args, profile, pretrained, out, args.checkpoint_dir or out / "checkpoints", root,
               overrides, cfg, data.train_set, data.val_set, data.test_set, data.class_names(),
               epochs, batch_size, steps, budget)


def detector_recipe(cfg: Any, lr: float | None = None) -> dict[str, Any]:
    """Faster R-CNN trains with OOGNet's own optimiser and schedule (``model.optimizer``):
    the two are the same kind of two-stage detector, so one recipe keeps them comparable.
    ``lr`` replaces the learning rate (``--detector-lr``)."""
    opt = cfg.model.optimizer
    return {"optimizer": str(opt.get("name", "sgd")), "lr": float(opt.lr if lr is None else lr),
            "momentum": float(opt.momentum), "weight_decay": float(opt.weight_decay),
            "warmup_steps": int(opt.get("warmup_iters", 0)),
            "lr_step_steps": int(opt.lr_step_iters), "lr_gamma": float(opt.lr_gamma)}


def model_key(row: TableRow, profile: Profile) -> str:
    """The trained model a row uses (rows of one FCGN backbone and modality share one)."""
    if row.kind == "fcgn":
        return f"fcgn_{profile.fcgn_backbones[row.fcgn_backbone]}_{row.modality}"
    return row.kind


def networks_run(row: TableRow, run: Run, trained: dict[str, Trained]) -> str:
    """What actually ran for ``row`` (the CPU profile swaps in smaller networks)."""
    p = run.profile
    if row.kind == "oognet":
        return f"OOGNet {trained['oognet'].model.config['backbone']}"
    grasp = (f"GR-ConvNet c={p.grconvnet_channels}, {run.args.grconvnet_loss} loss"
             if row.kind == "grconvnet" else f"FCGN {p.fcgn_backbones[row.fcgn_backbone]}")
    return f"Faster R-CNN {p.detector_backbone} + {grasp}"


@dataclass
class OOGNetRun:
    """The OOGNet kept for the table: its metrics row (``None`` when loaded), the record of
    its learning rate (``select_rate``) and the Hydra overrides it trained with."""

    row: dict[str, Any] | None
    selection: dict[str, Any]
    overrides: list[str]


def train_oognet(run: Run) -> tuple[Trained, OOGNetRun]:
    """OOGNet at each ``--oognet-lr`` (or at its config's rate), trained or loaded, and the
    one of the best validation mAPg among several."""
    rates = run.args.oognet_lr or [None]
    candidates: dict[float, Trained] = {}
    runs: dict[float, tuple[dict[str, Any] | None, list[str]]] = {}  # rate -> row, overrides
    for lr in rates:
        name = "oognet" if len(rates) == 1 else f"oognet_lr{lr:g}"
        overrides = run.overrides if lr is None else [*run.overrides, f"{OOGNET_LR}={lr:g}"]
        # Composed just before training: the config resolves its output folder lazily.
        cfg = run.cfg if lr is None else compose_run_config(overrides, run.out / name)
        spec = {**run.base_spec, "overrides": [  # how it trained (trainer) is no matter
            o for o in overrides if not o.startswith(("trainer=", "trainer."))]}
        rate = float(cfg.model.optimizer.lr)
        candidates[rate], row = load_or_train_oognet(run.ckpt_dir, name, spec, cfg,
                                                     run.out / name, run.device)
        runs[rate] = row, overrides
    kept, selection = select_rate(
        "OOGNet", candidates, run.val_set, "val_mapg",
        lambda model, samples: validation_mapg(model, samples, run.device))
    row, overrides = runs[selection["lr"]]
    # "given" None: the config's rate
    return kept, OOGNetRun(row, {**selection, "given": run.args.oognet_lr}, overrides)


def train_models(run: Run, rows: Sequence[TableRow]
                 ) -> tuple[dict[str, Trained], OOGNetRun | None, dict[str, Any] | None]:
    """Every model the rows need, trained on the shared budget or loaded; the OOGNet kept
    (``None`` without its row); the detector's learning rate and how it was chosen (``None``
    without a combined row)."""
    args, p, device = run.args, run.profile, run.device
    progress = not args.no_progress
    trained: dict[str, Trained] = {}
    oognet = None
    selection = None

    def pre(backbone: str) -> dict[str, Any]:
        return {"pretrained": run.pretrained,
                "weights_path": str(weights_file(args, backbone)) if run.pretrained else None}

    def dense(row: TableRow) -> Callable[[nn.Module], list[float]]:
        return lambda m: train_grasp_model(m, run.train_set, row.modality, p.input_size,
                                           run.epochs, p.grasp_lr, run.batch_size, args.seed,
                                           progress, run.num_workers)

    if any(r.kind != "oognet" for r in rows):
        kw = {"num_classes": len(run.class_names), "backbone": p.detector_backbone,
              **pre(p.detector_backbone), **p.detector_overrides}
        rates = args.detector_lr or [None]
        candidates = {}
        for lr in rates:
            recipe = detector_recipe(run.cfg, lr)
            name = "detector.pt" if len(rates) == 1 else f"detector_lr{recipe['lr']:g}.pt"
            candidates[recipe["lr"]] = load_or_train(
                run.ckpt_dir / name,
                {**run.base_spec, "model": "faster_rcnn", **kw, "optimizer": recipe},
                lambda: faster_rcnn(**kw),
                lambda m, r=recipe: train_detector(
                    m, run.train_set, run.epochs, batch_size=run.batch_size, seed=args.seed,
                    num_workers=run.num_workers, progress=progress, **r), device)
        trained["detector"], selection = select_rate("Faster R-CNN", candidates, run.val_set,
                                                     "val_box_ap50", validation_box_ap50)
        selection["given"] = args.detector_lr  # None: OOGNet's recipe
    for r in rows:
        key = model_key(r, p)
        if key in trained:
            continue
        grasp_spec = {**run.base_spec, "modality": r.modality, "input_size": p.input_size,
                      "lr": p.grasp_lr}
        if r.kind == "grconvnet":
            kw = {"in_channels": 4, "channels": p.grconvnet_channels,
                  "plate_height_frac": median_plate_height_frac(run.train_set),
                  "balanced_loss": args.grconvnet_loss == "balanced"}
            trained[key] = load_or_train(run.ckpt_dir / f"{key}.pt",
                                         {**grasp_spec, "model": "grconvnet", **kw},
                                         lambda kw=kw: GRConvNet(**kw), dense(r), device)
        elif r.kind == "fcgn":
            used = p.fcgn_backbones[r.fcgn_backbone]
            kw = {"backbone": used, **pre(used), "num_anchor_angles": 6}
            trained[key] = load_or_train(run.ckpt_dir / f"{key}.pt",
                                         {**grasp_spec, "model": "fcgn", **kw},
                                         lambda kw=kw: FCGN(**kw), dense(r), device)
        else:
            trained[key], oognet = train_oognet(run)
    return trained, oognet, selection


def validation_box_ap50(detector: nn.Module, samples: Sequence[Sample]) -> float:
    """Box AP@.5 (pycocotools, grasps ignored) of ``detector`` on ``samples``, in [0, 1]."""
    preds = []
    for s in samples:
        det = {k: v.cpu().numpy() for k, v in detect(detector, [s])[0].items()}
        preds.append(Predictions(boxes=det["boxes"], labels=det["labels"], scores=det["scores"],
                                 grasps=np.zeros((len(det["boxes"]), 5))))
    return coco_detection_map([ground_truth_of(s) for s in samples], preds)[1]


def validation_mapg(model: nn.Module, samples: Sequence[Sample], device: str) -> float:
    """mAPg (4.7.3) of OOGNet ``model`` on ``samples``, in [0, 1]."""
    infer = oognet_infer(model, device)
    return evaluate([ground_truth_of(s) for s in samples], [infer(s) for s in samples]).mapg


def select_rate(name: str, candidates: dict[float, Trained], val_set: GraspDataset,
                key: str, score: Callable[[nn.Module, Sequence[Sample]], float]
                ) -> tuple[Trained, dict[str, Any]]:
    """Of models ``name`` trained at several learning rates, the one of the best ``score``
    (in [0, 1]; ``key`` of VALIDATION_METRICS names it) on the validation images (the first
    on ties), and the record of the choice: ``{"lr", key: {rate: %}}``, ``key: None`` for a
    single candidate, which is taken as is."""
    if len(candidates) == 1:
        lr, only = next(iter(candidates.items()))
        return only, {"lr": lr, key: None}
    samples = held_out_samples(val_set)  # read once for all candidates
    scores = {lr: score(t.model, samples) for lr, t in candidates.items()}
    best = max(scores, key=lambda lr: scores[lr])
    listed = ", ".join(f"lr {lr:g}: {_pct(v):.1f} %" for lr, v in scores.items())
    print(f"{name}, validation {VALIDATION_METRICS[key]} ({len(val_set)} images): {listed}; "
          f"keeping lr {best:g}")
    return candidates[best], {"lr": best, key: {f"{lr:g}": _pct(v) for lr, v in scores.items()}}


def score_models(run: Run, rows: Sequence[TableRow], trained: dict[str, Trained],
                 samples: Sequence[Sample]
                 ) -> dict[str, tuple[GraspEvaluation, float, list[Predictions]]]:
    """mAPg report, fps and predictions of every distinct model on the test samples."""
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
        fps = measure_fps(infer, samples[:run.profile.fps_images], run.profile.fps_warmup,
                          run.device)
        scored[key] = (evaluate(gts, preds), fps, preds)
    return scored


def held_out_samples(dataset: GraspDataset) -> list[Sample]:
    """The test split in memory, without the masks and metric depth nobody here reads."""
    samples = []
    for i in range(len(dataset)):
        s = dataset[i]
        s.pop("depth_m")
        s["target"].pop("masks")
        samples.append(s)
    return samples


def main(argv: Sequence[str] | None = None) -> list[dict[str, Any]]:
    args = parse_args(argv)
    started = datetime.now()
    torch.set_num_threads(args.num_threads)
    run = prepare(args, started)
    print(run.budget)
    selected = [r for r in ROWS if r.key in args.rows]
    trained, oognet, selection = train_models(run, selected)
    samples = held_out_samples(run.test_set)
    scored = score_models(run, selected, trained, samples)

    rows = []
    for r in selected:
        key = model_key(r, run.profile)
        ev, fps, preds = scored[key]
        detector_s = trained["detector"].train_s if r.kind != "oognet" else 0.0
        rows.append({"algorithm": r.name, "key": r.key, "mapg": _pct(ev.mapg),
                     "thesis_mapg": r.thesis_mapg, "fps": round(fps, 2),
                     "thesis_fps": r.thesis_fps,
                     "detections_per_image": detections_per_image(preds),
                     "box_ap50": _pct(ev.detection_ap50),
                     "box_map": _pct(ev.detection_map),
                     "top1_grasp": _pct(ev.top1_grasp_success),
                     **top1_outcome_shares(ev),
                     "top1_angle_error_median": median_angle_error(ev),
                     "networks": networks_run(r, run, trained),
                     "train_s": round(trained[key].train_s + detector_s, 1),
                     "loaded": trained[key].loaded, "n_test": len(samples),
                     "input_size": run.profile.input_size, "device": run.device})
    table = markdown(rows, run.budget + rate_note("Faster R-CNN", selection)
                     + rate_note("OOGNet", oognet and oognet.selection))
    print("\n" + table)

    out = run.out
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "table_4_4.csv", rows)
    atomic_write_text(out / "table_4_4.md", "# Table 4.4 (thesis 4.7.3)\n\n" + table)
    shown = samples[:run.profile.figure_scenes]
    titles: dict[str, str] = {}
    for r in selected:
        titles.setdefault(model_key(r, run.profile),
                          f"{networks_run(r, run, trained)} ({r.modality.upper()})")
    panels = figure_panels(shown, dict(enumerate(run.class_names, start=1)),
                           {k: scored[k][2][:len(shown)] for k in titles}, titles)
    save_png_atomic(out / "predictions.png",
                    lambda path: save_figure(panels, path, cols=len(titles) + 1))
    fig = angle_error_figure({t: scored[k][0].top1_angle_errors_deg for k, t in titles.items()})
    save_png_atomic(out / "angle_errors.png", lambda path: fig.savefig(path, dpi=120))
    settings = {
        "command": [sys.argv[0], *(sys.argv[1:] if argv is None else argv)],
        "started": started.isoformat(timespec="seconds"),
        "finished": datetime.now().isoformat(timespec="seconds"),
        "profile": "tiny" if args.tiny else args.profile,
        "profile_settings": asdict(run.profile), "seed": args.seed, "dataset": str(run.root),
        "classes": run.class_names, "train_ids": list(run.train_set.image_ids),
        "test_ids": list(run.test_set.image_ids), "epochs": run.epochs,
        "batch_size": run.batch_size, "optimizer_steps": run.steps,
        "augmentation": None if run.cfg.data.augment is None else dict(run.cfg.data.augment),
        "pretrained": run.pretrained, "grasp_score_threshold": GRASP_SCORE_THRESHOLD,
        "oognet_overrides": oognet.overrides if oognet else run.overrides,
        "oognet_run": oognet and oognet.row, "oognet_lr": oognet and oognet.selection,
        "checkpoint_dir": str(run.ckpt_dir), "device": run.device,
        "detector_lr": selection,
        "num_threads": args.num_threads,
        "fps": {"images": min(run.profile.fps_images, len(samples)),
                "warmup": run.profile.fps_warmup, "batch": 1},
        "train_loss": {k: t.history for k, t in trained.items()},
        "versions": package_versions(), "machine": cpu_model(), "code": code_version(),
        "dataset_sha256": file_sha256(run.root / "annotations.json"),
        "images_sha256": images_sha256(run.root), "budget": run.budget,
    }
    atomic_write_text(out / "settings.json", json.dumps(settings, indent=2, default=str))
    print(f"outputs: {out}")
    return rows


if __name__ == "__main__":
    warnings.filterwarnings("ignore", ".*does not have many workers.*")
    main()
