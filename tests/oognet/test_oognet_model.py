"""OOGNet wired end to end (thesis 4.4, Fig. 4.5): shapes, foreground-only grasp branch, empty
targets, weights loading, export round trip, one SGD step and a tiny overfit to full mAPg, on
the ResNet-18 profile with 64×64 synthetic RGB-D scenes.

Shapes: N images, R objects, G grasps, K classes.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import torch
from torchvision.models import resnet18
from torchvision.models.detection.image_list import ImageList

from oognet.metrics.mapg import mapg
from oognet.model import OOGNet, fit_target_stats, load_oognet, oognet, save_oognet
from oognet.model.backbone import TwoStreamBackbone
from oognet.model.inference import optimise_for_inference
from oognet.model.rpn import fit_anchor_sizes, input_scale
from oognet.optim import optimizer_and_schedule
from oognet.training.grasp import ground_truth_of, predictions_of

SIZE = 64
SMALL = {"min_size": SIZE, "max_size": SIZE, "rois_per_image": 32, "rpn_post_nms_top_n": (100, 50)}


@pytest.fixture(autouse=True)
def seeded() -> None:
    """Every test starts from torch seed 0 (one thread comes from conftest.py)."""
    torch.manual_seed(0)


def scene(box: tuple[int, int, int, int], colour: tuple[int, int, int], label: int,
          theta_rad: float) -> tuple[torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
    """A coloured rectangle on grey, raised in the depth image, with two grasps."""
    x1, y1, x2, y2 = box
    rgb = torch.full((3, SIZE, SIZE), 40, dtype=torch.uint8)
    rgb[:, y1:y2, x1:x2] = torch.tensor(colour, dtype=torch.uint8)[:, None, None]
    depth = torch.full((3, SIZE, SIZE), 200, dtype=torch.uint8)
    depth[:, y1:y2, x1:x2] = 90
    cx, cy = (x1 + x2) / 2, (y1 + y2) / 2
    target = {"boxes": torch.tensor([box], dtype=torch.float32), "labels": torch.tensor([label]),
              "grasps": torch.tensor([[cx, cy, 0.8 * (x2 - x1), 6.0, theta_rad],
                                      [x1 + 4.0, cy, 5.0, 4.0, theta_rad + 0.5]]),
              "grasp_object": torch.tensor([0, 0])}
    return rgb, depth, target


def empty_target() -> dict[str, torch.Tensor]:
    return {"boxes": torch.zeros(0, 4), "labels": torch.zeros(0, dtype=torch.int64),
            "grasps": torch.zeros(0, 5), "grasp_object": torch.zeros(0, dtype=torch.int64)}


@pytest.fixture
def batch() -> tuple[list[torch.Tensor], list[torch.Tensor], list[dict[str, torch.Tensor]]]:
    scenes = [scene((10, 15, 40, 45), (220, 30, 30), 1, 0.0),
              scene((25, 10, 55, 35), (30, 200, 40), 2, 1.2)]
    return [s[0] for s in scenes], [s[1] for s in scenes], [s[2] for s in scenes]


def small_model(**kwargs: object) -> OOGNet:
    return oognet(2, backbone="resnet18", pretrained=False, **{**SMALL, **kwargs})


def test_training_losses_and_eval_outputs(batch):
    rgb, depth, targets = batch
    model = small_model()
    losses = model(rgb, depth, targets)
    assert set(losses) == {"loss_objectness", "loss_rpn_box_reg", "loss_classifier",
                           "loss_box_reg", "loss_grasp"}
    assert all(v.ndim == 0 and torch.isfinite(v) for v in losses.values())
    assert losses["loss_grasp"] > 0 and losses["loss_box_reg"] > 0
    model.eval()
    with torch.no_grad():
        out = model(rgb, depth)
    assert len(out) == 2
    for det in out:
        n = det["boxes"].shape[0]
        assert det["boxes"].shape == (n, 4) and det["grasps"].shape == (n, 5)
        assert det["labels"].shape == det["scores"].shape == (n,)
        assert ((det["labels"] >= 1) & (det["labels"] <= 2)).all()
        assert (det["grasps"][:, 2:4] > 0).all()


def test_empty_target_image_trains_and_background_only_batch_has_no_box_or_grasp_loss(batch):
    rgb, depth, targets = batch
    model = small_model()
    mixed = model(rgb, depth, [targets[0], empty_target()])
    assert all(torch.isfinite(v) for v in mixed.values())
    calls = []
    model.roi_heads.grasp_head.register_forward_hook(lambda m, i, o: calls.append(i[0].shape[0]))
    empty = model(rgb, depth, [empty_target(), empty_target()])
    assert empty["loss_box_reg"].item() == 0.0 and empty["loss_grasp"].item() == 0.0
    assert empty["loss_classifier"] > 0
    assert calls == []  # no foreground ROI: the grasp branch does not run


def test_loss_weights_scale_the_box_and_grasp_terms(batch, tmp_path: Path):
    rgb, depth, targets = batch
    torch.manual_seed(3)
    unit = small_model()(rgb, depth, targets)
    torch.manual_seed(3)
    model = small_model(box_weight=0.5, grasp_weight=0.0)
    weighted = model(rgb, depth, targets)
    assert unit["loss_grasp"] > 0 and weighted["loss_grasp"].item() == 0.0
    assert torch.allclose(weighted["loss_box_reg"], 0.5 * unit["loss_box_reg"])
    assert torch.allclose(weighted["loss_classifier"], unit["loss_classifier"])
    assert load_oognet(save_oognet(model, tmp_path / "m.pt")).roi_heads.grasp_weight == 0.0
    with pytest.raises(ValueError, match="grasp_weight"):
        small_model(grasp_weight=-1.0)


def test_best_grasp_target_is_the_minimum_over_the_objects_rectangles(batch, tmp_path: Path):
    """``grasp_target="best"``: each ROI's grasp loss is the least over its object's two
    rectangles, so with the same weights and the same sampled ROIs the total grasp loss is
    below that of the nearest-centre target, and only the grasp term changes. Each object gets a
    rectangle at its centre far wider than the object (nearest to most ROIs, a poor fit for an
    untrained prediction of codes near 0) and one of the object's width 2 px beside it."""
    rgb, depth, targets = batch
    for t in targets:
        (x1, y1, x2, y2), theta = t["boxes"][0].tolist(), float(t["grasps"][0, 4])
        cx, cy = (x1 + x2) / 2, (y1 + y2) / 2
        t["grasps"] = torch.tensor([[cx, cy, 8.0 * (x2 - x1), 6.0, theta],
                                    [cx + 2.0, cy, x2 - x1, 6.0, theta]])
    torch.manual_seed(5)
    nearest_model = small_model()
    torch.manual_seed(7)
    nearest = nearest_model(rgb, depth, targets)
    best_model = small_model(grasp_target="best")
    best_model.load_state_dict(nearest_model.state_dict())
    torch.manual_seed(7)  # same ROI sample and dropout masks
    best = best_model(rgb, depth, targets)
    assert 0 < best["loss_grasp"] < nearest["loss_grasp"]
    for k in ("loss_objectness", "loss_rpn_box_reg", "loss_classifier", "loss_box_reg"):
        assert torch.equal(best[k], nearest[k]), k
    best["loss_grasp"].backward()
    assert best_model.roi_heads.grasp_head.fc[0].weight.grad.abs().sum() > 0
    loaded = load_oognet(save_oognet(best_model, tmp_path / "m.pt"))
    assert loaded.roi_heads.grasp_target == "best"
    with pytest.raises(ValueError, match="grasp_target"):
        small_model(grasp_target="random")


def test_agnostic_grasp_output_trains_one_grasp_from_every_class(batch, tmp_path: Path):
    """``grasp_output="agnostic"``: 5 grasp outputs instead of 5·k. On a batch whose objects
    are all of class 1, the per-class head's class-2 block gets no gradient; the agnostic
    head's one block does. The choice survives save/load and every detection gets a grasp."""
    rgb, depth, targets = batch  # classes 1 and 2
    assert small_model(grasp_output="agnostic")(rgb, depth, targets)["loss_grasp"] > 0
    targets[1]["labels"] = torch.tensor([1])
    grads = {}
    for output in ("per_class", "agnostic"):
        torch.manual_seed(5)
        model = small_model(grasp_output=output)
        model(rgb, depth, targets)["loss_grasp"].backward()
        grads[output] = model.roi_heads.grasp_head.fc[-1].weight.grad.abs().sum(dim=1)
    assert grads["per_class"].shape == (10,) and grads["agnostic"].shape == (5,)
    assert (grads["per_class"][:5] > 0).all() and (grads["per_class"][5:] == 0).all()
    assert (grads["agnostic"] > 0).all()
    loaded = load_oognet(save_oognet(model, tmp_path / "m.pt")).eval()
    assert loaded.config["grasp_output"] == "agnostic"
    with torch.no_grad():
        out = loaded(rgb, depth)
    assert all(d["grasps"].shape == (d["boxes"].shape[0], 5) for d in out)
    assert sum(d["boxes"].shape[0] for d in out) > 0
    with pytest.raises(ValueError, match="grasp_output"):
        small_model(grasp_output="shared")


def grasp_losses_on_fixed_features(model: OOGNet, rgb: list[torch.Tensor],
                                   depth: list[torch.Tensor],
                                   targets: list[dict[str, torch.Tensor]],
                                   steps: int = 9) -> list[float]:
    """The grasp loss over ``steps`` AdamW steps of the grasp head's last layers only (``fc``),
    everything else frozen, batch norm in eval and the same seed every step (the same proposals,
    ROI sample and dropout masks), so only those layers can lower it."""
    fc = model.roi_heads.grasp_head.fc
    model.requires_grad_(False)
    fc.requires_grad_(True)
    for m in model.modules():
        if isinstance(m, torch.nn.BatchNorm2d):
            m.eval()
    optimiser = torch.optim.AdamW(fc.parameters(), lr=1e-3)
    losses = []
    for _ in range(steps):
        torch.manual_seed(1)
        loss = model(rgb, depth, targets)["loss_grasp"]
        losses.append(loss.item())
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    return losses


def test_cell_grasp_output_learns_and_decodes_at_the_best_cell(batch, tmp_path: Path):
    """``grasp_output="cells"``: a quality and a grasp code per cell of the 7×7 trunk map. On
    fixed ROI features (all but the per-cell layers frozen, the same sampling every step) its
    grasp loss falls; with the last layer zeroed every cell ties, the first cell wins and each
    grasp sits at the centre of its box's top-left cell; the choice survives save/load."""
    rgb, depth, targets = batch
    model = small_model(grasp_output="cells")
    heads = model.roi_heads
    fc = heads.grasp_head.fc
    assert fc[-1].out_channels == 1 + 5 and heads.cell_output
    heads.set_target_stats(fit_target_stats(targets, heads.grasp_coder))
    grasp_losses = grasp_losses_on_fixed_features(model, rgb, depth, targets)
    assert grasp_losses[0] > 0 and all(math.isfinite(v) for v in grasp_losses)
    assert grasp_losses[-1] < 0.5 * grasp_losses[0]
    loaded = load_oognet(save_oognet(model, tmp_path / "m.pt")).eval()
    assert loaded.config["grasp_output"] == "cells"
    torch.nn.init.zeros_(loaded.roi_heads.grasp_head.fc[-1].weight)
    torch.nn.init.zeros_(loaded.roi_heads.grasp_head.fc[-1].bias)
    loaded.roi_heads.grasp_mean.zero_()
    with torch.no_grad():
        out = loaded(rgb, depth)
    boxes, grasps = torch.cat([d["boxes"] for d in out]), torch.cat([d["grasps"] for d in out])
    assert grasps.shape[0] > 0 and grasps.shape == (boxes.shape[0], 5)
    cell = (boxes[:, 2:] - boxes[:, :2]) / 7
    torch.testing.assert_close(grasps[:, :2], boxes[:, :2] + cell / 2, atol=1e-3, rtol=0)
    with pytest.raises(ValueError, match="per cell"):
        small_model(grasp_output="cells", grasp_target="best")


def test_grasp_branch_runs_only_on_foreground_and_on_detections(batch):
    rgb, depth, targets = batch
    model = small_model()
    heads = model.roi_heads
    sampled, calls = [], []
    select = heads.select_training_samples

    def spy(proposals, targets):
        out = select(proposals, targets)
        sampled.append(torch.cat(out[2]))
        return out

    heads.select_training_samples = spy
    heads.grasp_head.register_forward_hook(lambda m, i, o: calls.append(i[0].shape[0]))
    model(rgb, depth, targets)
    n_fg = int((sampled[0] >= 1).sum())
    assert 0 < n_fg < sampled[0].numel()
    assert calls == [n_fg]  # every object has grasps, so every foreground ROI, nothing else
    model.eval()
    calls.clear()
    with torch.no_grad():
        out = model(rgb, depth)
    assert calls == [sum(d["boxes"].shape[0] for d in out)]


def test_image_without_proposals_gets_no_detections(batch):
    # An untrained RPN can lose every proposal to its size and score filters; inference must
    # still return an empty result for that image (validation runs early in training).
    rgb, depth, _ = batch
    model = small_model().eval()
    model.rpn.register_forward_hook(lambda m, i, out: ([p[:0] for p in out[0]], out[1]))
    with torch.no_grad():
        out = model(rgb, depth)
    assert len(out) == 2
    for det in out:
        assert det["boxes"].shape == (0, 4) and det["grasps"].shape == (0, 5)
        assert det["labels"].shape == det["scores"].shape == (0,)


def test_cos_sin_encoding_outputs_six_codes_per_class(batch):
    rgb, depth, targets = batch
    model = small_model(angle_encoding="cos_sin")
    assert model.roi_heads.grasp_head.fc[-1].out_features == 6 * 2
    assert torch.isfinite(model(rgb, depth, targets)["loss_grasp"])
    model.eval()
    with torch.no_grad():
        assert model(rgb, depth)[0]["grasps"].shape[1] == 5


def test_angle_bins_output_trains_detects_and_survives_save_load(batch, tmp_path: Path):
    """``angle_encoding="bins"``: 4 + 2B codes per class; on fixed ROI features (everything but
    the grasp FC layers frozen, batch norm in eval, the same sampling every step) the grasp
    loss of eq. 4.9 with the bins code falls, and the bin count survives save/load."""
    rgb, depth, targets = batch
    model = small_model(angle_encoding="bins", angle_bins=4)
    fc = model.roi_heads.grasp_head.fc
    assert fc[-1].out_features == (4 + 2 * 4) * 2
    model.roi_heads.set_target_stats(fit_target_stats(targets, model.roi_heads.grasp_coder))
    assert torch.equal(model.roi_heads.grasp_std[4:], torch.ones(8))
    grasp_losses = grasp_losses_on_fixed_features(model, rgb, depth, targets)
    assert grasp_losses[0] > 0 and all(math.isfinite(v) for v in grasp_losses)
    assert grasp_losses[-1] < 0.25 * grasp_losses[0]
    loaded = load_oognet(save_oognet(model, tmp_path / "m.pt")).eval()
    assert loaded.config["angle_encoding"] == "bins" and loaded.config["angle_bins"] == 4
    with torch.no_grad():
        out = loaded(rgb, depth)
    grasps = torch.cat([d["grasps"] for d in out])
    assert grasps.shape[0] > 0 and grasps.shape[1] == 5
    assert ((grasps[:, 4] >= -math.pi / 2) & (grasps[:, 4] < math.pi / 2)).all()


def test_bad_inputs_raise_clear_errors(batch):
    rgb, depth, targets = batch
    model = small_model()
    with pytest.raises(TypeError, match="lists of"):
        model(rgb[0], depth[0], targets)
    with pytest.raises(ValueError, match="both be"):
        model([rgb[0]], [depth[0][:, :32]], targets[:1])
    with pytest.raises(ValueError, match="lacks"):
        model(rgb, depth, [{"boxes": t["boxes"], "labels": t["labels"]} for t in targets])
    with pytest.raises(ValueError, match="backbone must be one of"):
        oognet(2, backbone="vgg16", pretrained=False)
    with pytest.raises(ValueError, match="unknown oognet options"):
        oognet(2, backbone="resnet18", pretrained=False, min_sise=64)


def test_missing_weights_file_explains_what_to_do(tmp_path: Path):
    missing = tmp_path / "resnet18.pth"
    with pytest.raises(FileNotFoundError, match="not found") as err:
        oognet(2, backbone="resnet18", weights_path=missing)
    assert str(missing) in str(err.value) and "pretrained=False" in str(err.value)
    with pytest.raises(FileNotFoundError, match="no weights_path"):
        oognet(2, backbone="resnet18")
    with pytest.raises(ValueError, match="pretrained=False"):
        oognet(2, backbone="resnet18", weights_path=missing, pretrained=False)


def test_local_weights_go_into_both_streams_and_the_grasp_trunk(tmp_path: Path):
    net = resnet18(weights=None)
    path = tmp_path / "resnet18.pth"
    torch.save(net.state_dict(), path)
    model = oognet(2, backbone="resnet18", weights_path=path)
    assert model.config["norm"] == "frozen_bn"
    conv = net.conv1.weight
    assert torch.equal(model.backbone.rgb_stream[0].weight, conv)
    assert torch.equal(model.backbone.depth_stream[0].weight, conv)
    assert model.backbone.rgb_stream[0].weight is not model.backbone.depth_stream[0].weight
    trunk = model.roi_heads.grasp_head.trunk
    assert torch.equal(trunk[0].conv1.weight, net.layer3[1].conv1.weight)  # layer3[1:] first
    assert torch.equal(trunk[-1][-1].conv2.weight, net.layer4[-1].conv2.weight)


def test_new_layers_start_from_n_0_0_02_and_the_resnet_parts_from_the_weights_file(
        tmp_path: Path):
    """4.6.2: the layers ResNet does not have (RPN head, class/box head and predictor, the grasp
    branch's fully connected layers) start from N(0, 0.02) with zero biases; the streams and
    the grasp trunk keep the weights file's values."""
    net = resnet18(weights=None)
    path = tmp_path / "resnet18.pth"
    torch.save(net.state_dict(), path)
    model = oognet(2, backbone="resnet18", weights_path=path)
    heads = model.roi_heads
    new = [m for part in (model.rpn.head, heads.box_head, heads.box_predictor,
                          heads.grasp_head.fc)
           for m in part.modules() if isinstance(m, torch.nn.Conv2d | torch.nn.Linear)]
    assert len(new) >= 6
    for layer in new:
        w = layer.weight.detach()
        if w.numel() >= 2000:  # enough draws for the sample std to be within 10 % of 0.02
            assert abs(w.std().item() - 0.02) < 0.002 and abs(w.mean().item()) < 0.002
        assert w.abs().max() < 0.02 * 7 and torch.equal(layer.bias, torch.zeros_like(layer.bias))
    assert torch.equal(heads.grasp_head.trunk[0].conv1.weight, net.layer3[1].conv1.weight)
    assert torch.equal(model.backbone.depth_stream[0].weight, net.conv1.weight)


def test_resnet_box_head_is_a_separate_copy_of_the_grasp_trunk(batch, tmp_path: Path):
    rgb, depth, targets = batch
    net = resnet18(weights=None)
    path = tmp_path / "resnet18.pth"
    torch.save(net.state_dict(), path)
    model = oognet(2, backbone="resnet18", weights_path=path, box_head="resnet", **SMALL)
    box_trunk, grasp_trunk = model.roi_heads.box_head[0], model.roi_heads.grasp_head.trunk
    assert torch.equal(box_trunk[0].conv1.weight, net.layer3[1].conv1.weight)  # same start
    assert box_trunk[0].conv1.weight is not grasp_trunk[0].conv1.weight  # own weights
    assert model.roi_heads.box_head(torch.zeros(3, 256, 14, 14)).shape == (3, 512)
    assert model.roi_heads.box_predictor.cls_score.in_features == 512
    losses = model(rgb, depth, targets)
    sum(losses.values()).backward()
    assert box_trunk[0].conv1.weight.grad.abs().sum() > 0  # the class/box loss reaches it
    assert load_oognet(save_oognet(model, tmp_path / "m.pt")).config["box_head"] == "resnet"
    with pytest.raises(ValueError, match="box_head"):
        small_model(box_head="vgg")


def test_resnet18_split_shapes():
    model = small_model()
    assert model.backbone.out_channels == 256
    feats = model.backbone(torch.zeros(1, 6, SIZE, SIZE))["0"]
    assert feats.shape == (1, 256, SIZE // 8, SIZE // 8)
    assert model.roi_heads.grasp_head.trunk(torch.zeros(2, 256, 14, 14)).shape == (2, 512, 7, 7)


def test_resnet101_profile_matches_the_thesis_shapes():
    model = oognet(5, backbone="resnet101", pretrained=False)
    assert isinstance(model.backbone, TwoStreamBackbone)
    assert model.backbone.out_channels == 1024
    trunk = model.roi_heads.grasp_head.trunk
    assert len(trunk) == 14 + 1 and len(trunk[-1]) == 3  # layer3[9:] + layer4 (3 blocks)
    assert trunk[0].conv1.in_channels == 1024 and trunk[0].downsample is None
    assert model.rpn.head.cls_logits.out_channels == 9
    assert model.roi_heads.grasp_head.fc[-1].out_features == 5 * 5
    n_params = sum(p.numel() for p in model.parameters())
    assert 55e6 < n_params < 65e6
    with torch.no_grad():
        feats = model.backbone.eval()(torch.zeros(1, 6, 224, 224))["0"]
    assert feats.shape == (1, 1024, 28, 28)  # 4.4.1


def test_export_round_trip_keeps_stats_config_and_outputs(batch, tmp_path: Path):
    rgb, depth, targets = batch
    model = small_model(angle_encoding="cos_sin")
    model.set_target_stats(fit_target_stats(targets, model.roi_heads.grasp_coder))
    path = save_oognet(model, tmp_path / "ckpt" / "oognet.pt")
    assert sorted(p.name for p in path.parent.iterdir()) == ["oognet.pt"]  # no temp file left
    loaded = load_oognet(path)
    assert loaded.config == model.config
    for name in ("box_mean", "box_std", "grasp_mean", "grasp_std"):
        assert torch.equal(getattr(loaded.roi_heads, name), getattr(model.roi_heads, name))
    assert not torch.equal(model.roi_heads.grasp_std, torch.ones(6))
    model.eval()
    with torch.no_grad():
        a, b = model(rgb, depth), loaded(rgb, depth)
    for da, db in zip(a, b, strict=True):
        for key in ("boxes", "labels", "scores", "grasps"):
            assert torch.allclose(da[key].float(), db[key].float(), atol=1e-5)


def test_one_sgd_step_of_the_thesis_recipe_lowers_the_loss_on_a_fixed_batch(batch, one_step):
    """One step of 4.6.3's optimiser (SGD, lr 1e-4, momentum 0.9) lowers the joint loss (RPN
    + eq. 4.8) on the same batch. The seed is reset before each forward, so both see the same
    anchor and ROI samples and dropout masks; batch norm normalises by the batch either way."""
    rgb, depth, targets = batch
    model = small_model()
    model.set_target_stats(fit_target_stats(targets, model.roi_heads.grasp_coder))

    def joint_loss() -> torch.Tensor:
        torch.manual_seed(1)
        return sum(model(rgb, depth, targets).values())

    optimiser, _ = optimizer_and_schedule(list(model.parameters()), "sgd", lr=1e-4,
                                          momentum=0.9, weight_decay=0.0, warmup_iters=0,
                                          lr_step_iters=10_000, lr_gamma=0.1)
    before, after = one_step(joint_loss, optimiser)
    assert torch.isfinite(before) and after < before, (before.item(), after.item())


@pytest.mark.slow
def test_tiny_model_overfits_two_scenes_to_full_mapg(batch):
    """120 Adam steps on two scenes: the joint loss falls to under half its start and, scored
    on the same scenes by the evaluator (4.7.3), every object is found with a correct grasp
    ranked first (mAPg 1.0), through the eager model and both fast inference paths. At lr 3e-4
    this held from step 100 to 150 at torch seeds 0-4. Two torch threads: the run is
    convolution-bound and the suite runs one test at a time."""
    torch.set_num_threads(2)  # the autouse one_thread fixture restores the count after
    rgb, depth, targets = batch
    model = small_model()
    model.set_target_stats(fit_target_stats(targets, model.roi_heads.grasp_coder))
    optimiser = torch.optim.Adam(model.parameters(), lr=3e-4)
    history = []
    for _ in range(120):
        losses = model(rgb, depth, targets)
        total = sum(losses.values())
        optimiser.zero_grad()
        total.backward()
        optimiser.step()
        history.append(total.item())
    assert all(math.isfinite(v) for v in history)
    assert sum(history[-5:]) / 5 < 0.5 * history[0]
    model.eval()
    with torch.no_grad():
        out = model(rgb, depth)
    truth = [ground_truth_of({"rgb": r, "target": t}) for r, t in zip(rgb, targets, strict=True)]
    score, per_class = mapg(truth, [predictions_of(d) for d in out])
    assert per_class == {1: 1.0, 2: 1.0} and score == 1.0
    # The fast inference path finds the same, in float32 and rounded to bfloat16.
    for precision in ("float32", "bfloat16"):
        with torch.inference_mode():
            fast = optimise_for_inference(model, precision=precision)(rgb, depth)
        assert mapg(truth, [predictions_of(d) for d in fast])[0] == 1.0, precision


def test_input_scale_follows_the_rcnn_transform():
    # 480×640 with min 128 / max 192: the shorter side decides (128 / 480).
    assert input_scale(480, 640, 128, 192) == pytest.approx(128 / 480)
    # a wide image: the longer side would pass max_size, so it decides (192 / 900).
    assert input_scale(300, 900, 128, 192) == pytest.approx(192 / 900)
    transform = oognet(1, "resnet18", pretrained=False, min_size=128, max_size=192).transform
    batch, _ = transform([torch.zeros(6, 300, 900)])
    assert batch.image_sizes[0] == (round(300 * 192 / 900), 192)


def test_fit_anchor_sizes_are_quantiles_of_box_scale_in_input_pixels():
    # Squares of side 10, 20, ..., 110 px in 200×200 images resized to 100 px: scales 5..55.
    boxes = [torch.tensor([[0.0, 0.0, s, s]]) for s in range(10, 111, 10)]
    sizes = fit_anchor_sizes(boxes, [(200, 200)] * len(boxes), 100, 100, (0.0, 0.5, 1.0))
    assert sizes == (5.0, 30.0, 55.0)
    # a 4×16 box has scale 8 (sqrt of its area); degenerate boxes are ignored
    thin = [torch.tensor([[0.0, 0.0, 4.0, 16.0], [3.0, 3.0, 3.0, 9.0]])]
    assert fit_anchor_sizes(thin, [(64, 64)], 64, 64) == (8.0, 8.0, 8.0)
    with pytest.raises(ValueError, match="positive area"):
        fit_anchor_sizes([torch.zeros(0, 4)], [(64, 64)], 64, 64)
    with pytest.raises(ValueError, match="box sets"):
        fit_anchor_sizes(boxes, [(64, 64)], 64, 64)


@pytest.mark.parametrize("backbone", ["resnet18", "resnet101"])
def test_stream_stride_4_halves_the_stride_and_keeps_every_weight(backbone):
    """``stream_stride=4`` (ablation): the merged map has 4x the cells of the thesis' stride-8
    map and the RPN 4x the anchors, from the same parameters (so ImageNet weights still
    load): only the strides of ``layer2[0]`` change."""
    size = {"resnet18": 64, "resnet101": 32}[backbone]
    models = {s: oognet(2, backbone=backbone, pretrained=False, min_size=size, max_size=size,
                        stream_stride=s) for s in (8, 4)}
    images = torch.rand(1, 6, size, size)
    for s, model in models.items():
        features = model.backbone(images)
        assert features["0"].shape[-2:] == (size // s, size // s)
        anchors = model.rpn.anchor_generator(ImageList(images, [(size, size)]), [features["0"]])
        assert anchors[0].shape == (9 * (size // s) ** 2, 4)  # 9 anchors per cell (4.4.1)
    fine, thesis = models[4].state_dict(), models[8].state_dict()
    assert {k: v.shape for k, v in fine.items()} == {k: v.shape for k, v in thesis.items()}
    with pytest.raises(ValueError, match="stream_stride"):
        small_model(stream_stride=2)


def test_stream_stride_4_trains_detects_and_survives_save_load(batch, tmp_path: Path):
    rgb, depth, targets = batch
    model = small_model(stream_stride=4, grasp_output="agnostic")
    losses = model(rgb, depth, targets)
    assert all(torch.isfinite(v) for v in losses.values()) and losses["loss_grasp"] > 0
    sum(losses.values()).backward()
    assert model.backbone.rgb_stream[-1][0].conv1.weight.grad.abs().sum() > 0
    loaded = load_oognet(save_oognet(model, tmp_path / "m.pt")).eval()
    assert loaded.config["stream_stride"] == 4
    assert loaded.backbone(torch.rand(1, 6, SIZE, SIZE))["0"].shape[-1] == SIZE // 4
    with torch.no_grad():
        out = loaded(rgb, depth)
    assert all(d["grasps"].shape == (d["boxes"].shape[0], 5) for d in out)
