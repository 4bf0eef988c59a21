"""scripts/table_4_4.py end to end with ``--tiny`` on a toy dataset written here (coloured
boxes on a table, 96 x 128 px): every row of Table 4.4 is trained, scored, timed and written,
and a second run loads the checkpoints instead of training."""

from __future__ import annotations

import csv
import hashlib
import importlib.util
import json
import math
import platform

import numpy as np
import pytest
import torch
import torchvision
from omegaconf import OmegaConf


@pytest.fixture
def table(script_module):
    """scripts/table_4_4.py as a module."""
    return script_module("table_4_4")


@pytest.mark.slow
def test_tiny_run_writes_every_output_and_reuses_checkpoints(table, tmp_path, capsys,
                                                             boxes_dataset):
    root = boxes_dataset(tmp_path / "boxes", n_images=6)
    ckpt = tmp_path / "ckpt"
    args = ["--tiny", "--root", str(root), "--checkpoint-dir", str(ckpt), "--no-progress",
            "--num-threads", "1", "--device", "cpu", "--detector-lr", "0.002", "0.001"]
    rows = table.main([*args, "--out", str(tmp_path / "run1")])
    out = tmp_path / "run1"
    for name in ("table_4_4.csv", "table_4_4.md", "settings.json", "predictions.png",
                 "angle_errors.png"):
        assert (out / name).is_file(), name
    printed = capsys.readouterr().out
    assert ("| Algorithm | mAPg (%) | thesis mAPg (%) | fps | thesis fps | detections / image |"
            in printed)
    assert "Training budget of every model" in printed
    assert "| Algorithm | correct | angle off (overlap ok) |" in printed
    keys = [r["key"] for r in rows]
    assert keys[0] == "grconvnet_rgbd" and keys[-1] == "oognet"
    fcgn_present = importlib.util.find_spec("oognet.baselines.fcgn") is not None
    assert len(keys) == (6 if fcgn_present else 2)
    with (out / "table_4_4.csv").open() as f:
        csv_rows = list(csv.DictReader(f))
    assert [r["key"] for r in csv_rows] == keys
    thesis = {r.key: (r.thesis_mapg, r.thesis_fps) for r in table.ROWS}
    for r in csv_rows:
        assert 0.0 <= float(r["mapg"]) <= 100.0 and float(r["fps"]) > 0
        assert (float(r["thesis_mapg"]), float(r["thesis_fps"])) == thesis[r["key"]]
        shares = [float(r[f"top1_{o}"]) for o in table.OUTCOMES]  # every object counted once
        assert sum(shares) == pytest.approx(100.0, abs=0.3)
        assert float(r["top1_correct"]) == float(r["top1_grasp"])
        median = float(r["top1_angle_error_median"])  # NaN when no top-1 grasp overlaps
        assert math.isnan(median) or 0.0 <= median <= 90.0
        assert float(r["detections_per_image"]) >= 0.0
    assert thesis["oognet"] == (80.4, 11.1) and thesis["grconvnet_rgbd"] == (72.1, 46.9)
    settings = json.loads((out / "settings.json").read_text())
    assert settings["seed"] == 0 and settings["epochs"] == 2 and settings["batch_size"] == 2
    assert len(settings["train_ids"]) == 2 and len(settings["test_ids"]) == 1
    assert settings["optimizer_steps"] == 2
    losses = settings["train_loss"]  # per epoch, OOGNet's from its own logs
    assert len(losses["oognet"]) == len(losses["grconvnet"]) == settings["epochs"]
    assert all(math.isfinite(v) and v > 0 for v in losses["oognet"])
    assert settings["versions"]["numpy"] == np.__version__ and settings["machine"]
    assert settings["code"] == table.code_version()
    assert settings["dataset_sha256"] == hashlib.sha256(
        (root / "annotations.json").read_bytes()).hexdigest()
    assert settings["images_sha256"] == table.images_sha256(root)
    chosen = settings["detector_lr"]  # one detector per rate, the better on validation kept
    assert chosen["given"] == [0.002, 0.001] and chosen["lr"] in (0.002, 0.001)
    assert set(chosen["val_box_ap50"]) == {"0.002", "0.001"}
    assert f"Faster R-CNN learning rate {chosen['lr']:g}, the best validation" in printed
    for name in ("detector_lr0.002.pt", "detector_lr0.001.pt", "grconvnet.pt", "oognet.pt",
                 "oognet.json"):
        assert (ckpt / name).is_file(), name

    shown = [a for a in args if a != "--no-progress"]  # progress bars change nothing trained
    again = table.main([*shown, "--out", str(tmp_path / "run2"), "--rows", "grconvnet_rgbd",
                        "oognet"])
    assert all(r["loaded"] for r in again)
    reloaded = json.loads((tmp_path / "run2" / "settings.json").read_text())["train_loss"]
    assert reloaded["oognet"] == losses["oognet"]
    first = {r["key"]: r["mapg"] for r in rows}
    assert {r["key"]: r["mapg"] for r in again} == {k: first[k] for k in
                                                    ("grconvnet_rgbd", "oognet")}


def test_detections_per_image_is_the_mean_count_after_nms(table):

    def preds(n: int):
        return table.Predictions(boxes=np.zeros((n, 4)), labels=np.zeros(n, int),
                                 scores=np.zeros(n), grasps=np.zeros((n, 5)))

    assert table.detections_per_image([preds(0), preds(2), preds(5)]) == pytest.approx(7 / 3,
                                                                                       abs=0.005)
    assert table.detections_per_image([preds(4)]) == 4.0
    assert math.isnan(table.detections_per_image([]))


def test_checkpoint_trained_otherwise_is_refused(table, tmp_path):
    path = tmp_path / "m.pt"
    build = lambda: torch.nn.Linear(2, 1)  # noqa: E731
    table.load_or_train(path, {"seed": 0, "lr": 0.1}, build, lambda m: [1.0], "cpu")
    loaded = table.load_or_train(path, {"seed": 0, "lr": 0.1}, build, lambda m: [2.0], "cpu")
    assert loaded.loaded and loaded.history == [1.0]
    with pytest.raises(ValueError, match=r"m\.pt was trained with other settings \(lr\)"):
        table.load_or_train(path, {"seed": 0, "lr": 0.2}, build, lambda m: [], "cpu")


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


def test_detector_learning_rate_is_chosen_on_validation_box_ap50(table, tmp_path, boxes_dataset):
    from oognet.data.dataset import GraspDataset

    val = GraspDataset(boxes_dataset(tmp_path / "boxes", n_images=4))
    targets = [val[i]["target"] for i in range(len(val))]
    blind = table.Trained(_ReplayDetector(targets, shift=500.0), 1.0, False, [1.0])
    exact = table.Trained(_ReplayDetector(targets, shift=0.0), 2.0, False, [1.0])
    samples = table.held_out_samples(val)
    assert table.validation_box_ap50(exact.model, samples) == pytest.approx(1.0)
    assert table.validation_box_ap50(blind.model, samples) == pytest.approx(0.0)
    chosen, record = table.select_rate("Faster R-CNN", {1e-3: blind, 3e-4: exact}, val,
                                       "val_box_ap50", table.validation_box_ap50)
    assert chosen is exact and record["lr"] == 3e-4
    assert record["val_box_ap50"] == {"0.001": pytest.approx(0.0),
                                      "0.0003": pytest.approx(100.0)}
    assert "rate 0.0003, the best validation box AP50 of 0.001 (0.0 %), 0.0003 (100.0 %)" in (
        table.rate_note("Faster R-CNN", record))
    only, record = table.select_rate("Faster R-CNN", {1e-3: blind}, val, "val_box_ap50",
                                     table.validation_box_ap50)  # nothing to choose from
    assert only is blind and record == {"lr": 1e-3, "val_box_ap50": None}
    assert table.rate_note("Faster R-CNN", record) == " Faster R-CNN learning rate 0.001."
    recipe = table.detector_recipe(table.compose_run_config(["experiment=oognet_cpu"],
                                                            tmp_path / "cfg"), 3e-4)
    assert recipe["lr"] == 3e-4 and recipe["optimizer"] == "adamw"


@pytest.mark.slow
def test_oognet_learning_rate_is_chosen_on_validation_mapg(table, tmp_path, capsys, boxes_dataset):
    root = boxes_dataset(tmp_path / "boxes", n_images=6)
    ckpt, out = tmp_path / "ckpt", tmp_path / "run"
    args = ["--tiny", "--root", str(root), "--checkpoint-dir", str(ckpt), "--no-progress",
            "--num-threads", "1", "--device", "cpu", "--rows", "oognet"]
    table.main([*args, "--out", str(out), "--oognet-lr", "0.002", "0.0005"])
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
        capsys.readouterr().out)
    with pytest.raises(ValueError, match="--oognet-lr and --override model.optimizer.lr"):
        table.main([*args, "--out", str(tmp_path / "clash"), "--oognet-lr", "0.002",
                    "--override", "model.optimizer.lr=0.001"])


def test_input_size_reaches_every_model(table):
    cpu = table.PROFILES["cpu"]
    assert table.with_input_size(cpu, None) is cpu
    p = table.with_input_size(cpu, 224)
    assert p.input_size == 224
    assert p.detector_overrides == {"min_size": 224, "max_size": 336}
    assert p.oognet_overrides[:len(cpu.oognet_overrides)] == cpu.oognet_overrides
    assert p.oognet_overrides[-2:] == ("++model.profile.min_size=224",
                                      "++model.profile.max_size=336")
    tiny = table.with_input_size(table.PROFILES["tiny"], 80)  # the later override wins in Hydra
    assert tiny.detector_overrides == {"min_size": 80, "max_size": 120}
    with pytest.raises(ValueError, match="--input-size"):
        table.with_input_size(cpu, 16)


def test_cpu_model_names_generation_and_kernels(table, tmp_path):
    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\ncpu family\t: 25\nmodel\t\t: 17\n"
                    "model name\t: AMD EPYC\nprocessor\t: 1\nmodel name\t: other\n")
    kernels = torch.backends.cpu.get_cpu_capability()
    assert table.cpu_model(info) == f"AMD EPYC (family 25, model 17; torch kernels {kernels})"
    assert table.cpu_model(tmp_path / "absent").endswith(f"(torch kernels {kernels})")


def test_images_hash_follows_pixels_not_annotations(table, tmp_path, boxes_dataset):
    root = boxes_dataset(tmp_path / "boxes", n_images=2)
    first = table.images_sha256(root)
    assert len(first) == 64 and table.images_sha256(root) == first
    (root / "annotations.json").write_text((root / "annotations.json").read_text() + " ")
    assert table.images_sha256(root) == first
    image = sorted((root / "rgb").iterdir())[0]
    data = bytearray(image.read_bytes())
    data[-1] ^= 1
    image.write_bytes(bytes(data))
    assert table.images_sha256(root) != first


def test_package_versions_name_what_is_missing(table, monkeypatch):
    monkeypatch.setattr(table, "PROVENANCE_PACKAGES", ("numpy", "no-such-package-here"))
    versions = table.package_versions()
    assert versions == {"python": platform.python_version(), "numpy": np.__version__,
                        "no-such-package-here": "absent"}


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


def test_full_profile_names_every_missing_weights_file_before_training(table, tmp_path,
                                                                        boxes_dataset):
    root = boxes_dataset(tmp_path / "boxes", n_images=4)
    base = ["--profile", "full", "--root", str(root), "--weights-dir", str(tmp_path / "none"),
            "--out", str(tmp_path / "run"), "--device", "cpu", "--no-progress"]
    with pytest.raises(FileNotFoundError) as err:
        table.main(base)
    message = str(err.value)
    files = table.RESNET_WEIGHT_FILES
    for backbone in ("resnet50", "resnet101"):
        assert str(tmp_path / "none" / files[backbone]) in message
    assert "--no-pretrained" in message
    with pytest.raises(FileNotFoundError) as err:  # GR-ConvNet's row needs the detector's alone
        table.main([*base, "--rows", "grconvnet_rgbd"])
    assert files["resnet50"] in str(err.value) and files["resnet101"] not in str(err.value)
    assert not (tmp_path / "run" / "checkpoints").exists()  # nothing trained


@pytest.mark.slow
def test_full_profile_trains_every_thesis_size_model_from_the_weights_files(table, tmp_path,
                                                                            boxes_dataset):
    """The GPU command's path on the CPU at a budget of one step per stage: thesis sizes
    (ResNet-50 detector, FCGN on ResNet-50 and -101, GR-ConvNet c = 32, two-stream ResNet-101
    OOGNet, 224 px), each ResNet built from its file in --weights-dir."""
    root = boxes_dataset(tmp_path / "boxes", n_images=6)
    weights, ckpt, out = tmp_path / "weights", tmp_path / "ckpt", tmp_path / "run"
    weights.mkdir()
    markers = {}
    for seed, backbone in enumerate(("resnet50", "resnet101")):
        state = _imagenet_stand_in(weights / table.RESNET_WEIGHT_FILES[backbone], backbone, seed)
        markers[backbone] = {k: state[f"{k}.running_mean"] for k in ("layer1.0.bn1",
                                                                      "layer4.0.bn1")}
    budget = ["data.max_train_images=2", "data.batch_size=2", "data.num_workers=0",
              "model.epochs.rpn=1", "model.epochs.end_to_end=1"]
    rows = table.main(["--profile", "full", "--root", str(root), "--weights-dir", str(weights),
                       "--checkpoint-dir", str(ckpt), "--out", str(out), "--device", "cpu",
                       "--num-threads", "1", "--no-progress", "--override", *budget])
    assert [r["key"] for r in rows] == [r.key for r in table.ROWS]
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
