"""Table 4.4 (:mod:`oognet.evaluation`) end to end with the tiny profile on a toy dataset
written here (coloured boxes on a table, 96 x 128 px): every row is trained, scored, timed and
written (``scripts/table_4_4.py --tiny``), and a second run loads the checkpoints instead of
training; its parts (checkpoint cache, learning-rate choice, profiles, dataset hashes) alone."""

from __future__ import annotations

import csv
import hashlib
import importlib.util
import json
import math
import re
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
import torchvision
from omegaconf import OmegaConf

from bcirun.config import compose_run_config
from oognet.baselines.common import RESNET_WEIGHT_FILES
from oognet.data.dataset import GraspDataset
from oognet.evaluation.checkpoint_cache import Trained, load_or_train
from oognet.evaluation.dataset_hash import images_sha256
from oognet.evaluation.inference import held_out_samples, validation_box_ap50
from oognet.evaluation.profiles import PROFILES, ROWS, with_input_size
from oognet.evaluation.rate_selection import rate_note, select_rate
from oognet.evaluation.table_4_4 import table_4_4
from oognet.evaluation.table_4_4_report import OUTCOMES, detections_per_image
from oognet.evaluation.table_4_4_setup import Options
from oognet.evaluation.table_4_4_training import detector_recipe
from oognet.metrics.mapg import Predictions

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "table_4_4.py"
TINY = {"tiny": True, "no_progress": True, "num_threads": 1, "device": "cpu"}


def run_table(tmp_path: Path, out: Path, **options) -> list[dict]:
    """One run of the table into ``out``, written; its rows."""
    result = table_4_4(Options(data_dir=tmp_path / "data", out=out, **options))
    result.write()
    return result.rows


@pytest.mark.slow
def test_tiny_run_writes_every_output_and_reuses_checkpoints(tmp_path, boxes_dataset):
    root = boxes_dataset(tmp_path / "boxes", n_images=6)
    ckpt = tmp_path / "ckpt"
    out = tmp_path / "run1"
    printed = subprocess.run(  # the command line, end to end
        [sys.executable, str(SCRIPT), "--tiny", "--root", str(root), "--checkpoint-dir",
         str(ckpt), "--no-progress", "--num-threads", "1", "--device", "cpu", "--detector-lr",
         "0.002", "0.001", "--out", str(out)], capture_output=True, text=True, check=True).stdout
    for name in ("table_4_4.csv", "table_4_4.md", "settings.json", "predictions.png",
                 "angle_errors.png"):
        assert (out / name).is_file(), name
    assert printed.index("Training budget of every model") < printed.index("| Algorithm |")
    assert (out / "table_4_4.md").read_text().split("\n\n", 1)[1] in printed
    with (out / "table_4_4.csv").open() as f:
        csv_rows = list(csv.DictReader(f))
    keys = [r["key"] for r in csv_rows]
    assert keys[0] == "grconvnet_rgbd" and keys[-1] == "oognet"
    fcgn_present = importlib.util.find_spec("oognet.baselines.fcgn") is not None
    assert len(keys) == (6 if fcgn_present else 2)
    thesis = {r.key: (r.thesis_mapg, r.thesis_fps) for r in ROWS}
    scores_table = (out / "table_4_4.md").read_text().split("\n\n")[1].splitlines()[2:]
    markdown_rows = {line.split(" | ")[0][2:]: line.split(" | ") for line in scores_table}
    for r in csv_rows:
        assert 0.0 <= float(r["mapg"]) <= 100.0 and float(r["fps"]) > 0
        assert (float(r["thesis_mapg"]), float(r["thesis_fps"])) == thesis[r["key"]]
        # the fps of one timed test image after one warm-up image, on one thread
        assert (r["fps_runs"], r["fps_warmup"], r["fps_threads"]) == ("1", "1", "1")
        shown = markdown_rows[r["algorithm"]]  # ours beside the thesis' in the Markdown
        assert [float(c) for c in shown[1:5]] == pytest.approx(
            [float(r["mapg"]), *thesis[r["key"]][:1], float(r["fps"]), thesis[r["key"]][1]],
            abs=0.051)
        shares = [float(r[f"top1_{o}"]) for o in OUTCOMES]  # every object counted once
        assert sum(shares) == pytest.approx(100.0, abs=0.3)
        assert float(r["top1_correct"]) == float(r["top1_grasp"])
        median = float(r["top1_angle_error_median"])  # NaN when no top-1 grasp overlaps
        assert math.isnan(median) or 0.0 <= median <= 90.0
        assert float(r["detections_per_image"]) >= 0.0
    settings = json.loads((out / "settings.json").read_text())
    assert settings["seed"] == 0 and settings["epochs"] == 2 and settings["batch_size"] == 2
    assert len(settings["train_ids"]) == 2 and len(settings["test_ids"]) == 1
    assert settings["optimizer_steps"] == 2
    losses = settings["train_loss"]  # per epoch, OOGNet's from its own logs
    assert len(losses["oognet"]) == len(losses["grconvnet"]) == settings["epochs"]
    assert all(math.isfinite(v) and v > 0 for v in losses["oognet"])
    assert settings["versions"]["numpy"] == np.__version__ and settings["machine"]
    assert re.fullmatch(r"[0-9a-f]{40}(\+uncommitted changes)?", settings["code"])
    assert settings["arguments"]["seed"] == 0 and settings["arguments"]["detector_lr"] == [
        0.002, 0.001]
    assert settings["started"] <= settings["finished"]
    assert settings["dataset_sha256"] == hashlib.sha256(
        (root / "annotations.json").read_bytes()).hexdigest()
    assert settings["images_sha256"] == images_sha256(root)
    chosen = settings["detector_lr"]  # one detector per rate, the better on validation kept
    assert chosen["given"] == [0.002, 0.001] and chosen["lr"] in (0.002, 0.001)
    assert set(chosen["val_box_ap50"]) == {"0.002", "0.001"}
    assert f"Faster R-CNN learning rate {chosen['lr']:g}, the best validation" in printed
    for name in ("detector_lr0.002.pt", "detector_lr0.001.pt", "grconvnet.pt", "oognet.pt",
                 "oognet.json"):
        assert (ckpt / name).is_file(), name

    again = run_table(tmp_path, tmp_path / "run2", root=root, checkpoint_dir=ckpt,
                      detector_lr=[0.002, 0.001], rows=["grconvnet_rgbd", "oognet"],
                      **{**TINY, "no_progress": False})  # progress bars change nothing trained
    assert all(r["loaded"] for r in again)
    reloaded = json.loads((tmp_path / "run2" / "settings.json").read_text())["train_loss"]
    assert reloaded["oognet"] == losses["oognet"]
    first = {r["key"]: float(r["mapg"]) for r in csv_rows}
    assert {r["key"]: r["mapg"] for r in again} == {k: first[k] for k in
                                                    ("grconvnet_rgbd", "oognet")}


def test_detections_per_image_is_the_mean_count_after_nms():

    def preds(n: int):
        return Predictions(boxes=np.zeros((n, 4)), labels=np.zeros(n, int),
                                 scores=np.zeros(n), grasps=np.zeros((n, 5)))

    assert detections_per_image([preds(0), preds(2), preds(5)]) == pytest.approx(7 / 3,
                                                                                       abs=0.005)
    assert detections_per_image([preds(4)]) == 4.0
    assert math.isnan(detections_per_image([]))


def test_checkpoint_trained_otherwise_is_refused(tmp_path):
    path = tmp_path / "m.pt"
    build = lambda: torch.nn.Linear(2, 1)  # noqa: E731
    load_or_train(path, {"seed": 0, "lr": 0.1}, build, lambda m: [1.0], "cpu")
    loaded = load_or_train(path, {"seed": 0, "lr": 0.1}, build, lambda m: [2.0], "cpu")
    assert loaded.loaded and loaded.history == [1.0]
    with pytest.raises(ValueError, match=r"m\.pt was trained with other settings \(lr\)"):
        load_or_train(path, {"seed": 0, "lr": 0.2}, build, lambda m: [], "cpu")


class _ReplayDetector(torch.nn.Module):
    """Returns, call by call, the boxes it was given (one image per call), shifted by
    ``shift`` px: 0 gives box AP50 1, a shift beyond the boxes' size gives 0."""

    def __init__(self, targets: list[dict], shift: float) -> None:
        super().__init__()
        self.anchor = torch.nn.Parameter(torch.zeros(1))  # for the device lookup
        self.targets, self.shift, self.calls = targets, shift, 0

    def forward(self, images):
        t = self.targets[self.calls % len(self.targets)]
        self.calls += 1
        return [{"boxes": t["boxes"] + self.shift, "labels": t["labels"],
                 "scores": torch.ones(len(t["labels"]))}]


def test_detector_learning_rate_is_chosen_on_validation_box_ap50(tmp_path, boxes_dataset):
    val = GraspDataset(boxes_dataset(tmp_path / "boxes", n_images=4))
    targets = [val[i]["target"] for i in range(len(val))]
    blind = Trained(_ReplayDetector(targets, shift=500.0), 1.0, False, [1.0])
    exact = Trained(_ReplayDetector(targets, shift=0.0), 2.0, False, [1.0])
    samples = held_out_samples(val)
    assert validation_box_ap50(exact.model, samples) == pytest.approx(1.0)
    assert validation_box_ap50(blind.model, samples) == pytest.approx(0.0)
    chosen, record = select_rate("Faster R-CNN", {1e-3: blind, 3e-4: exact}, val,
                                       "val_box_ap50", validation_box_ap50)
    assert chosen is exact and record["lr"] == 3e-4
    assert record["val_box_ap50"] == {"0.001": pytest.approx(0.0),
                                      "0.0003": pytest.approx(100.0)}
    assert "rate 0.0003, the best validation box AP50 of 0.001 (0.0 %), 0.0003 (100.0 %)" in (
        rate_note("Faster R-CNN", record))
    only, record = select_rate("Faster R-CNN", {1e-3: blind}, val, "val_box_ap50",
                                     validation_box_ap50)  # nothing to choose from
    assert only is blind and record == {"lr": 1e-3, "val_box_ap50": None}
    assert rate_note("Faster R-CNN", record) == " Faster R-CNN learning rate 0.001."
    cfg = compose_run_config(["experiment=oognet_cpu", "model.optimizer.momentum=0.5"],
                             tmp_path / "cfg")
    opt = cfg.model.optimizer  # Faster R-CNN trains with OOGNet's optimiser and schedule
    recipe = detector_recipe(cfg)
    assert (recipe["optimizer"], recipe["lr"], recipe["momentum"], recipe["lr_step_steps"]) == (
        opt.name, opt.lr, 0.5, opt.lr_step_iters)
    assert detector_recipe(cfg, 3e-4) == {**recipe, "lr": 3e-4}  # only the rate replaced


@pytest.mark.slow
def test_oognet_learning_rate_is_chosen_on_validation_mapg(tmp_path, capsys, boxes_dataset):
    root = boxes_dataset(tmp_path / "boxes", n_images=6)
    ckpt, out = tmp_path / "ckpt", tmp_path / "run"
    args = {**TINY, "root": root, "checkpoint_dir": ckpt, "rows": ["oognet"]}
    run_table(tmp_path, out, oognet_lr=[0.002, 0.0005], **args)
    settings = json.loads((out / "settings.json").read_text())
    chosen = settings["oognet_lr"]  # one OOGNet per rate, the better on validation kept
    assert chosen["given"] == [0.002, 0.0005] and chosen["lr"] in (0.002, 0.0005)
    assert set(chosen["val_mapg"]) == {"0.002", "0.0005"}
    assert chosen["val_mapg"][f"{chosen['lr']:g}"] == max(chosen["val_mapg"].values())
    assert settings["oognet_overrides"][-1] == f"model.optimizer.lr={chosen['lr']:g}"
    kept_run = out / f"oognet_lr{chosen['lr']:g}"
    assert settings["oognet_run"]["export"] == str(kept_run / "oognet.pt")
    for rate in ("0.002", "0.0005"):
        assert (ckpt / f"oognet_lr{rate}.pt").is_file() and (ckpt / f"oognet_lr{rate}.json")
        assert (out / f"oognet_lr{rate}" / "metrics.csv").is_file()
        resolved = OmegaConf.load(out / f"oognet_lr{rate}" / "config_resolved.yaml")
        assert resolved.model.optimizer.lr == float(rate)  # each run trained at its own rate
    assert f"OOGNet learning rate {chosen['lr']:g}, the best validation mAPg" in (
        out / "table_4_4.md").read_text()  # the table's note says how the rate was set
    assert f"keeping lr {chosen['lr']:g}" in capsys.readouterr().out  # printed as it chose
    with pytest.raises(ValueError, match="--oognet-lr and --override model.optimizer.lr"):
        run_table(tmp_path, tmp_path / "clash", oognet_lr=[0.002],
                  override=["model.optimizer.lr=0.001"], **args)


def test_input_size_reaches_every_model():
    cpu = PROFILES["cpu"]
    assert with_input_size(cpu, None) is cpu
    p = with_input_size(cpu, 224)
    assert p.input_size == 224
    assert p.detector_overrides == {"min_size": 224, "max_size": 336}
    assert p.oognet_overrides[:len(cpu.oognet_overrides)] == cpu.oognet_overrides
    assert p.oognet_overrides[-2:] == ("++model.profile.min_size=224",
                                      "++model.profile.max_size=336")
    tiny = with_input_size(PROFILES["tiny"], 80)  # the later override wins in Hydra
    assert tiny.detector_overrides == {"min_size": 80, "max_size": 120}
    with pytest.raises(ValueError, match="--input-size"):
        with_input_size(cpu, 16)


def test_images_hash_follows_pixels_not_annotations(tmp_path, boxes_dataset):
    root = boxes_dataset(tmp_path / "boxes", n_images=2)
    first = images_sha256(root)
    assert len(first) == 64 and images_sha256(root) == first
    (root / "annotations.json").write_text((root / "annotations.json").read_text() + " ")
    assert images_sha256(root) == first
    image = sorted((root / "rgb").iterdir())[0]
    data = bytearray(image.read_bytes())
    data[-1] ^= 1
    image.write_bytes(bytes(data))
    assert images_sha256(root) != first


def _imagenet_stand_in(path, backbone: str, seed: int) -> dict[str, torch.Tensor]:
    """A torchvision ``backbone`` state dict saved at ``path`` whose batch-norm statistics are
    seeded random numbers, so that a model built from it can be told from one that was not:
    with ImageNet weights the backbones freeze their batch norms, and training keeps them."""
    g = torch.Generator().manual_seed(seed)
    with torch.random.fork_rng():  # the same convolutions at every run, global RNG untouched
        torch.manual_seed(seed)
        state = getattr(torchvision.models, backbone)(weights=None).state_dict()
    for key, value in state.items():
        if key.endswith("running_mean"):
            state[key] = torch.randn(value.shape, generator=g)
        elif key.endswith("running_var"):
            state[key] = 0.5 + torch.rand(value.shape, generator=g)
    torch.save(state, path)
    return state


def _copies(checkpoint, marker: torch.Tensor) -> int:
    """How many tensors of a loaded checkpoint (nested dicts and lists) equal ``marker``."""
    if isinstance(checkpoint, torch.Tensor):
        return int(checkpoint.shape == marker.shape and torch.equal(checkpoint, marker))
    if isinstance(checkpoint, dict):
        return sum(_copies(v, marker) for v in checkpoint.values())
    if isinstance(checkpoint, list | tuple):
        return sum(_copies(v, marker) for v in checkpoint)
    return 0


def test_full_profile_names_every_missing_weights_file_before_training(tmp_path, boxes_dataset):
    root = boxes_dataset(tmp_path / "boxes", n_images=4)
    base = {"profile": "full", "root": root, "weights_dir": tmp_path / "none", "device": "cpu",
            "no_progress": True}
    with pytest.raises(FileNotFoundError) as err:
        run_table(tmp_path, tmp_path / "run", **base)
    message = str(err.value)
    files = RESNET_WEIGHT_FILES
    for backbone in ("resnet50", "resnet101"):
        assert str(tmp_path / "none" / files[backbone]) in message
    assert "--no-pretrained" in message
    with pytest.raises(FileNotFoundError) as err:  # GR-ConvNet's row needs the detector's alone
        run_table(tmp_path, tmp_path / "run", rows=["grconvnet_rgbd"], **base)
    assert files["resnet50"] in str(err.value) and files["resnet101"] not in str(err.value)
    assert not (tmp_path / "run" / "checkpoints").exists()  # nothing trained


@pytest.mark.slow
def test_full_profile_trains_every_thesis_size_model_from_the_weights_files(tmp_path,
                                                                            boxes_dataset,
                                                                            monkeypatch):
    """The GPU command's path on the CPU at a budget of one step per stage: thesis sizes
    (ResNet-50 detector, FCGN on ResNet-50 and -101, GR-ConvNet c = 32, two-stream ResNet-101
    OOGNet), each ResNet built from its file in --weights-dir. The input is the toy frames'
    own 96 px instead of 224 and the frame-rate timing has one warm-up call instead of the
    profile's 10, which only cut the test's time."""
    monkeypatch.setitem(PROFILES, "full", replace(PROFILES["full"], fps_warmup=1))
    root = boxes_dataset(tmp_path / "boxes", n_images=6)
    weights, ckpt, out = tmp_path / "weights", tmp_path / "ckpt", tmp_path / "run"
    weights.mkdir()
    markers = {}
    for seed, backbone in enumerate(("resnet50", "resnet101")):
        state = _imagenet_stand_in(weights / RESNET_WEIGHT_FILES[backbone], backbone, seed)
        markers[backbone] = {k: state[f"{k}.running_mean"] for k in ("layer1.0.bn1",
                                                                      "layer4.0.bn1")}
    budget = ["data.max_train_images=2", "data.batch_size=2", "data.num_workers=0",
              "model.epochs.rpn=1", "model.epochs.end_to_end=1"]
    rows = run_table(tmp_path, out, profile="full", root=root, weights_dir=weights,
                     checkpoint_dir=ckpt, device="cpu", num_threads=2, no_progress=True,
                     override=budget, input_size=96)
    assert [r["key"] for r in rows] == [r.key for r in ROWS]
    with (out / "table_4_4.csv").open() as f:
        networks = {r["key"]: r["networks"] for r in csv.DictReader(f)}
    assert networks["grconvnet_rgbd"] == ("Faster R-CNN resnet50 + GR-ConvNet c=32, "
                                          "balanced loss")
    assert networks["fcgn50_rgd"] == "Faster R-CNN resnet50 + FCGN resnet50"
    assert networks["fcgn101_rgb"] == "Faster R-CNN resnet50 + FCGN resnet101"
    assert networks["oognet"] == "OOGNet resnet101"
    settings = json.loads((out / "settings.json").read_text())
    assert settings["profile"] == "full" and settings["pretrained"] is True
    assert settings["optimizer_steps"] == 2
    resolved = OmegaConf.load(out / "oognet" / "config_resolved.yaml")
    assert resolved.model.backbone == "resnet101" and resolved.model.pretrained is True

    def copies(name: str, backbone: str, block: str) -> int:
        return _copies(torch.load(ckpt / name, weights_only=True), markers[backbone][block])

    # frozen batch norms keep the file's statistics through training: the weights were loaded
    assert copies("detector.pt", "resnet50", "layer1.0.bn1") == 1
    for modality in ("rgb", "rgd"):
        assert copies(f"fcgn_resnet50_{modality}.pt", "resnet50", "layer1.0.bn1") == 1
        assert copies(f"fcgn_resnet101_{modality}.pt", "resnet101", "layer1.0.bn1") == 1
        assert copies(f"fcgn_resnet101_{modality}.pt", "resnet50", "layer1.0.bn1") == 0
    assert copies("oognet.pt", "resnet101", "layer1.0.bn1") == 2  # the RGB and depth streams
    assert copies("oognet.pt", "resnet101", "layer4.0.bn1") == 1  # the grasp branch
