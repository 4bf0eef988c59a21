"""OOGNet training (thesis 4.6.3) and its Hydra side: the grasp experiments compose and
instantiate, the missing-weights error, the two stages, and ``train.py experiment=oognet_cpu``
end to end on a toy dataset written here (coloured boxes on a table, 96×128 px).
"""

from __future__ import annotations

import csv
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from hydra.utils import get_method, instantiate
from omegaconf import OmegaConf

from bcirun.config import compose_run_config, find_configs
from oognet.data.datamodule import GraspTrainingData, build_datamodule
from oognet.model import OOGNet, load_oognet
from oognet.model.heads import CellGraspHead, RoIBoxHead, RoIResNetHead
from oognet.training.grasp import (
    OOGNetModule,
    build_model,
    resolve_anchor_sizes,
    rpn_losses,
    run_grasp_experiment,
    split_batch,
)

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = find_configs()
GRASP_EXPERIMENTS = sorted(p.stem for p in (CONFIGS / "experiment").glob("oognet*.yaml"))
# A small, fast run of the CPU profile on the toy data (64 px input, narrow RPN sampling).
TOY = ["model.profile.min_size=64", "model.profile.max_size=96",
       "model.profile.rois_per_image=32", "data.batch_size=4",
       "data.val_fraction=0.25", "data.num_workers=0", "logger=csv"]



@pytest.fixture(scope="module")
def toy_root(tmp_path_factory: pytest.TempPathFactory, boxes_dataset) -> Path:
    return boxes_dataset(tmp_path_factory.mktemp("grasp") / "boxes")


def _toy_cfg(output_dir: Path, toy_root: Path, *overrides: str):
    """oognet_cpu on toy data, composed as a run in ``output_dir`` would see it."""
    return compose_run_config(["experiment=oognet_cpu", f"data.root={toy_root}", *TOY,
                               *overrides], output_dir)


def _optimizer(cfg) -> dict:
    """The run's ``model.optimizer`` node as the modules take it."""
    return OmegaConf.to_container(cfg.model.optimizer, resolve=True)


def test_grasp_experiments_exist():
    assert {"oognet", "oognet_cpu"} <= set(GRASP_EXPERIMENTS)


@pytest.mark.parametrize("experiment", GRASP_EXPERIMENTS)
def test_grasp_experiment_composes_and_instantiates(experiment, toy_root, tmp_path):
    # The full configuration without its weights file: the explicit random-start opt-out.
    cfg = compose_run_config([f"experiment={experiment}", f"data.root={toy_root}",
                              "model.pretrained=false"], tmp_path)
    assert get_method(cfg.runner) is run_grasp_experiment
    data = build_datamodule(cfg.data, cfg.seed)
    data.setup("fit")
    assert isinstance(data, GraspTrainingData)
    assert len(data.train_set) + len(data.val_set) + len(data.test_set) == 10
    assert not set(data.val_set.image_ids) & set(data.test_set.image_ids)
    model = build_model(cfg.model, data.class_names(), data.train_set)
    assert isinstance(model, OOGNet) and model.config["class_names"] == ["red_box", "blue_box"]
    assert model.config["backbone"] == cfg.model.backbone
    conf = OOGNetModule(model, "end_to_end", _optimizer(cfg)).configure_optimizers()
    assert conf["optimizer"].param_groups[0]["params"]  # the configured optimiser is usable
    trainer = instantiate(cfg.trainer, logger=False, enable_checkpointing=False)
    assert trainer.max_epochs == cfg.trainer.max_epochs


def test_thesis_configuration_builds_the_4_4_network_and_trains_with_the_4_6_3_recipe(
        toy_root, tmp_path):
    """``experiment=oognet`` gives the network of 4.4.1 (a 224 px image -> the 28×28×1024
    merged map) and the schedule of 4.6.3 (SGD, momentum 0.9, 1e-4 divided by 10 after
    10,000 iterations)."""
    cfg = compose_run_config(["experiment=oognet", f"data.root={toy_root}",
                              "model.pretrained=false"], tmp_path)
    model = build_model(cfg.model, ["red_box", "blue_box"]).eval()
    batch, _ = model.transform([torch.zeros(6, 224, 224)])
    with torch.no_grad():
        assert model.backbone(batch.tensors)["0"].shape == (1, 1024, 28, 28)
    conf = OOGNetModule(model, "end_to_end", _optimizer(cfg)).configure_optimizers()
    opt, sched = conf["optimizer"], conf["lr_scheduler"]["scheduler"]
    assert isinstance(opt, torch.optim.SGD) and opt.param_groups[0]["momentum"] == 0.9
    rates = [opt.defaults["lr"] * sched.lr_lambdas[0](i) for i in (0, 9_999, 10_000, 20_000)]
    np.testing.assert_allclose(rates, [1e-4, 1e-4, 1e-5, 1e-6], rtol=1e-9)


def test_leading_cpu_variant_is_oognet_cpu_with_its_three_table_4_4_overrides(compose_train):
    """``experiment=oognet_cpu_deep_head_stride4_cells`` is the run of the Table 4.4 summary
    (docs/results/table_4_4.md) that led the baseline: ``oognet_cpu`` with exactly those
    three overrides."""
    named = compose_train(["experiment=oognet_cpu_deep_head_stride4_cells"])
    by_hand = compose_train(["experiment=oognet_cpu", "model.box_head=resnet",
                             "model.profile.stream_stride=4", "model.grasp_output=cells"])
    assert named.model == by_hand.model and named.data == by_hand.data
    assert named.trainer == by_hand.trainer and named.seed == by_hand.seed
    assert named.experiment_name == "oognet_cpu_deep_head_stride4_cells"


def test_missing_weights_file_names_the_field_and_the_opt_out(toy_root, tmp_path):
    cfg = compose_run_config(["experiment=oognet", f"data.root={toy_root}",
                              f"model.weights_path={tmp_path}/none.pth"], tmp_path)
    with pytest.raises(FileNotFoundError, match=r"model\.weights_path=.*none\.pth.*"
                                                r"model\.pretrained=false"):
        run_grasp_experiment(cfg, tmp_path / "run")


def test_missing_dataset_names_data_root(tmp_path):
    cfg = compose_run_config(["experiment=oognet_cpu", f"data.root={tmp_path}/nothing"], tmp_path)
    with pytest.raises(FileNotFoundError, match=r"data\.root=.*nothing"):
        run_grasp_experiment(cfg, tmp_path / "run")


def test_rpn_stage_freezes_and_skips_the_roi_heads(toy_root, tmp_path):
    cfg = _toy_cfg(tmp_path, toy_root)
    data = build_datamodule(cfg.data, cfg.seed)
    data.setup("fit")
    model = build_model(cfg.model, data.class_names(), data.train_set)
    batch = [data.train_set[i] for i in range(2)]
    OOGNetModule(model, "rpn", _optimizer(cfg))
    assert not any(p.requires_grad for p in model.roi_heads.parameters())
    rgb, depth, targets = split_batch(batch)
    assert set(rpn_losses(model, rgb, depth, targets)) == {"loss_objectness", "loss_rpn_box_reg"}
    OOGNetModule(model, "end_to_end", _optimizer(cfg))
    assert all(p.requires_grad for p in model.roi_heads.parameters())
    with pytest.raises(ValueError, match="stage"):
        OOGNetModule(model, "rois", _optimizer(cfg))


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open() as f:
        return list(csv.DictReader(f))


@pytest.mark.slow
def test_train_py_fast_dev_run_writes_every_output(toy_root, tmp_path):
    out = tmp_path / "run"
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    proc = subprocess.run(
        [sys.executable, str(ROOT / "train.py"), "experiment=oognet_cpu", f"data.root={toy_root}",
         *TOY, "trainer.fast_dev_run=true", "num_threads=1", f"hydra.run.dir={out}"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    for name in ("config_resolved.yaml", "metrics.csv", "results.md", "oognet.pt",
                 "oognet.torchscript.pt"):
        assert (out / name).is_file(), name
    assert "| mAPg (%) |" in proc.stdout and "Table 4.4" in proc.stdout
    assert "experiment_name: oognet_cpu" in (out / "config_resolved.yaml").read_text()
    (row,) = _rows(out / "metrics.csv")
    assert row["seed"] == "0" and row["experiment"] == "oognet_cpu"
    assert 0.0 <= float(row["test_mapg"]) <= 100.0
    model = load_oognet(out / "oognet.pt")
    assert model.config["class_names"] == ["red_box", "blue_box"]


def _epoch_means(path: Path, key: str) -> list[float]:
    """Per-epoch mean of a per-step column of a CSVLogger metrics file."""
    sums: dict[int, list[float]] = {}
    for r in _rows(path):
        if r.get(key):
            sums.setdefault(int(r["epoch"]), []).append(float(r[key]))
    return [sum(v) / len(v) for _, v in sorted(sums.items())]


@pytest.mark.slow
def test_two_stage_run_learns_and_exports_the_best_checkpoint(tmp_path, boxes_dataset):
    # Two torch threads: the grasp trunk's convolutions are most of the run, the suite runs
    # one test at a time, and the bar below has a wide margin (see there).
    torch.set_num_threads(2)  # the autouse one_thread fixture restores the count after
    root = boxes_dataset(tmp_path / "boxes", n_images=20, seed=1)
    out = tmp_path / "run"
    cfg = _toy_cfg(out, root, "model.epochs.rpn=1", "model.epochs.end_to_end=6")
    result = run_grasp_experiment(cfg, out)
    rpn = _epoch_means(out / "logs" / "rpn" / "version_0" / "metrics.csv", "rpn/loss")
    e2e = _epoch_means(out / "logs" / "end_to_end" / "version_0" / "metrics.csv",
                       "end_to_end/loss")
    assert len(rpn) == 1 and len(e2e) == 6
    # The joint loss (RPN + eq. 4.8) falls: the last three epochs' mean below 0.85 x the first
    # epoch's (0.49-0.72 across seeds 0-5; a single last epoch scatters too much for a bar).
    assert sum(e2e[3:]) / 3 < 0.85 * e2e[0], e2e
    assert (out / "checkpoints" / "best.ckpt").is_file()
    assert (out / "training_curves.png").stat().st_size > 0
    assert result.row["checkpoint"].endswith("best.ckpt")
    assert math.isfinite(result.row["best_val_mapg"])
    assert (result.row["n_train"], result.row["n_val"], result.row["n_test"]) == (12, 4, 4)
    ckpt = torch.load(out / "checkpoints" / "best.ckpt", map_location="cpu", weights_only=False)
    assert ckpt["hyper_parameters"]["run_config"]["experiment_name"] == "oognet_cpu"
    assert ckpt["hyper_parameters"]["optimizer"] == _optimizer(cfg)
    assert ckpt["hyper_parameters"]["stage"] == "end_to_end"
    model = load_oognet(out / "oognet.pt")   # the exported best model, with its stats
    torch.testing.assert_close(model.roi_heads.grasp_std,
                               result_model_stats(ckpt, "roi_heads.grasp_std"))


def test_anchor_sizes_come_from_the_profile_the_training_boxes_or_the_config(toy_root,
                                                                            tmp_path):
    profile = _toy_cfg(tmp_path, toy_root, "model.profile.anchor_sizes=[12,24,48]").model
    assert resolve_anchor_sizes(profile, None) == (12.0, 24.0, 48.0)
    assert build_model(profile, ["red_box", "blue_box"]).rpn.anchor_generator.sizes == (
        (12.0, 24.0, 48.0),)
    cfg = _toy_cfg(tmp_path, toy_root, "model.anchor_sizes=fit")
    data = build_datamodule(cfg.data, cfg.seed)
    data.setup("fit")
    # By hand: sqrt(w·h) of every training box, times the 64 px input's scale (images 96×128).
    scale = min(64 / 96, 96 / 128)
    sides = torch.cat([torch.sqrt((b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1]))
                       for b in (torch.as_tensor(data.train_set.raw(i)["target"]["boxes"])
                                 for i in range(len(data.train_set)))]) * scale
    expected = [round(2 * float(torch.quantile(sides.double(), q))) / 2 for q in (0.1, 0.5, 0.9)]
    fitted = resolve_anchor_sizes(cfg.model, data.train_set)
    assert list(fitted) == expected
    model = build_model(cfg.model, data.class_names(), data.train_set)
    assert model.config["anchor_sizes"] == fitted
    assert model.rpn.anchor_generator.sizes == (fitted,)
    fixed = _toy_cfg(tmp_path, toy_root, "model.anchor_sizes=[8,16,32]")
    assert resolve_anchor_sizes(fixed.model, None) == (8.0, 16.0, 32.0)
    with pytest.raises(ValueError, match="needs the training set"):
        resolve_anchor_sizes(cfg.model, None)
    for bad in ("[8,16]", "[8,16,-1]", "auto"):
        with pytest.raises(ValueError, match="model.anchor_sizes must be"):
            resolve_anchor_sizes(_toy_cfg(tmp_path, toy_root, f"model.anchor_sizes={bad}").model,
                                 None)


def result_model_stats(ckpt: dict, name: str) -> torch.Tensor:
    """A buffer of the wrapped OOGNet from a Lightning checkpoint's state dict."""
    return ckpt["state_dict"][f"model.{name}"]


@pytest.mark.parametrize("name", ["sgd", "adamw"])
def test_schedule_warms_up_then_divides_by_ten(name, toy_root, tmp_path):
    """Linear warm-up over ``warmup_iters``, then the rate of 4.6.3 divided by 10 every
    ``lr_step_iters`` steps; the optimiser is the one named."""
    cfg = _toy_cfg(tmp_path, toy_root)
    model = build_model(cfg.model, ["red_box", "blue_box"])
    module = OOGNetModule(model, "rpn", {"name": name, "lr": 0.1, "warmup_iters": 3,
                                         "lr_step_iters": 5, "lr_gamma": 0.1})
    conf = module.configure_optimizers()
    opt, sched = conf["optimizer"], conf["lr_scheduler"]["scheduler"]
    assert type(opt).__name__ == {"sgd": "SGD", "adamw": "AdamW"}[name]
    rates = []
    for _ in range(12):
        rates.append(opt.param_groups[0]["lr"])
        opt.step()
        sched.step()
    np.testing.assert_allclose(rates, [0.025, 0.05, 0.075, 0.1, 0.1, 0.01, 0.01, 0.01, 0.01,
                                       0.01, 0.001, 0.001], rtol=1e-9)


def test_unknown_optimizer_is_named(toy_root, tmp_path):
    model = build_model(_toy_cfg(tmp_path, toy_root).model, ["red_box", "blue_box"])
    with pytest.raises(ValueError, match="model.optimizer.name"):
        OOGNetModule(model, "rpn", {"name": "lbfgs", "lr": 0.1})
    with pytest.raises(TypeError, match="lr_step"):
        OOGNetModule(model, "rpn", {"name": "sgd", "lr": 0.1, "lr_step": 5})


def test_loss_weights_and_box_head_come_from_the_model_config(toy_root, tmp_path):
    names = ["red_box", "blue_box"]
    thesis = build_model(_toy_cfg(tmp_path, toy_root).model, names).roi_heads
    assert (thesis.box_weight, thesis.grasp_weight) == (1.0, 1.0)  # λ = λ' = 1 (4.4.3)
    assert isinstance(thesis.box_head, RoIBoxHead)
    cfg = _toy_cfg(tmp_path, toy_root, "model.loss.grasp_weight=0", "model.loss.box_weight=2",
                   "model.box_head=resnet", "model.loss.grasp_target=best",
                   "model.grasp_output=agnostic")
    heads = build_model(cfg.model, names).roi_heads
    assert (heads.box_weight, heads.grasp_weight) == (2.0, 0.0)
    assert (thesis.grasp_target, heads.grasp_target) == ("nearest", "best")
    assert (thesis.grasp_head.num_classes, heads.grasp_head.num_classes) == (2, 1)  # 5·k | 5
    assert isinstance(heads.box_head, RoIResNetHead)
    cells = build_model(_toy_cfg(tmp_path, toy_root, "model.grasp_output=cells").model, names)
    assert isinstance(cells.roi_heads.grasp_head, CellGraspHead)
