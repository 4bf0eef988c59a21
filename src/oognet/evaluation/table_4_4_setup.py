"""The settings of one run of Table 4.4 (:mod:`oognet.evaluation.table_4_4`): the options it
is asked for, and what it fixes before training: profile, dataset, OOGNet's composed config
and the budget every model gets (the same training images, augmentation, batch size and
epochs, hence the same number of optimiser steps)."""

from __future__ import annotations

import math
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any

from bcirun.config import compose_run_config
from oognet.baselines.common import RESNET_WEIGHT_FILES
from oognet.data.datamodule import build_datamodule
from oognet.data.dataset import GraspDataset
from oognet.evaluation.profiles import PROFILES, ROWS, Profile, TableRow, with_input_size

OOGNET_LR = "model.optimizer.lr"  # the Hydra key Options.oognet_lr sets


@dataclass
class Options:
    """What one run of the table is asked for (``scripts/table_4_4.py``'s options).

    ``profile``: ``"cpu"`` or ``"full"``; ``tiny``: the wiring-check profile instead;
    ``root``: the dataset (default ``data_dir/grasp_sim`` if present, else one rendered with
    ``n_images`` scenes, under ``data_dir``); ``out``: the run folder; ``checkpoint_dir``: the
    cache (default ``out/checkpoints``); ``rows``: keys of
    :data:`~oognet.evaluation.profiles.ROWS`; ``weights_dir``: torchvision ImageNet state dicts
    (default ``data_dir/weights``); ``pretrained``: ``None`` for the profile's; ``grconvnet_loss``:
    ``"balanced"`` or ``"paper"``; ``input_size``: px of every model (``None``: the
    profile's); ``detector_lr``/``oognet_lr``: learning rates to choose from (``None``: the
    config's); ``override``: extra Hydra overrides of OOGNet's config; ``command``: the command
    line, recorded.
    """

    data_dir: Path
    out: Path
    profile: str = "cpu"
    tiny: bool = False
    root: Path | None = None
    n_images: int | None = None
    checkpoint_dir: Path | None = None
    seed: int = 0
    rows: list[str] = field(default_factory=lambda: [r.key for r in ROWS])
    weights_dir: Path | None = None
    pretrained: bool | None = None
    device: str = "cpu"
    num_threads: int = 1
    grconvnet_loss: str = "balanced"
    input_size: int | None = None
    detector_lr: list[float] | None = None
    oognet_lr: list[float] | None = None
    override: list[str] = field(default_factory=list)
    no_progress: bool = False
    command: list[str] = field(default_factory=list)

    @property
    def weights_folder(self) -> Path:
        return self.weights_dir if self.weights_dir is not None else self.data_dir / "weights"

    @property
    def profile_name(self) -> str:
        return "tiny" if self.tiny else self.profile


def resolve_root(options: Options, profile: Profile, out: Path) -> Path:
    """The dataset folder: ``root``, else ``data_dir/grasp_sim``, else one rendered here."""
    if options.root is not None:
        if not (options.root / "annotations.json").is_file():
            raise FileNotFoundError(f"--root {options.root}: no annotations.json there; render "
                                    f"a dataset with scripts/make_grasp_dataset.py --out "
                                    f"{options.root}, or leave --root out")
        return options.root
    default = options.data_dir / "grasp_sim"
    if not options.tiny and (default / "annotations.json").is_file():
        return default
    from oognet.sim.generate import generate_dataset

    n = options.n_images or profile.n_images
    root = out / "dataset" if options.tiny else options.data_dir / f"grasp_sim_{n}"
    if not (root / "annotations.json").is_file():
        print(f"rendering {n} scenes with oognet.sim into {root}")
        generate_dataset(root, n_images=n, seed=options.seed, progress=not options.no_progress)
    return root


def weights_file(options: Options, backbone: str) -> Path:
    """The local ImageNet state dict of ``backbone`` in the weights folder."""
    return options.weights_folder / RESNET_WEIGHT_FILES[backbone]


def oognet_overrides(options: Options, profile: Profile, root: Path,
                     pretrained: bool) -> list[str]:
    """Hydra overrides of OOGNet's run: experiment, data, seed, weights, device, user's."""
    out = [f"experiment={profile.oognet_experiment}", f"data.root={root}",
           f"seed={options.seed}", *profile.oognet_overrides]
    if pretrained:
        backbone = compose_run_config([f"experiment={profile.oognet_experiment}"],
                                      tempfile.gettempdir()).model.backbone
        out += ["model.pretrained=true",
                f"model.weights_path={weights_file(options, backbone)}"]
    else:
        out += ["model.pretrained=false"]
    if str(options.device).startswith("cuda"):
        out.append("trainer=gpu")
    if options.no_progress:
        out.append("trainer.enable_progress_bar=false")
    return [*out, *options.override]


def check_weight_files(options: Options, profile: Profile, rows: Sequence[TableRow],
                       oognet_backbone: str) -> None:
    """With ImageNet weights, every file the selected rows need must exist before anything
    trains; one error lists all that are missing."""
    needed = {oognet_backbone} if any(r.kind == "oognet" for r in rows) else set()
    if any(r.kind != "oognet" for r in rows):
        needed.add(profile.detector_backbone)
    needed |= {profile.fcgn_backbones[r.fcgn_backbone] for r in rows if r.kind == "fcgn"}
    missing = [str(weights_file(options, b)) for b in sorted(needed)
               if not weights_file(options, b).is_file()]
    if missing:
        raise FileNotFoundError(
            f"ImageNet weights not found: {', '.join(missing)}. Save torchvision's state dicts "
            f"there (torch.save(torchvision.models.resnet50(weights='IMAGENET1K_V1')"
            f".state_dict(), path) on a machine with internet access), point --weights-dir at "
            f"them, or pass --no-pretrained to train from random weights explicitly.")


@dataclass
class Run:
    """Everything one invocation fixed before training: options, data, the shared budget."""

    options: Options
    profile: Profile
    pretrained: bool
    out: Path
    ckpt_dir: Path
    root: Path
    overrides: list[str]
    cfg: Any  # OOGNet's composed run config
    train_set: GraspDataset
    val_set: GraspDataset  # OOGNet's checkpoint-selection images, for the rate choices
    test_set: GraspDataset
    class_names: list[str]
    epochs: int
    batch_size: int
    steps: int
    budget: str
    started: datetime

    @property
    def device(self) -> str:
        return str(self.options.device)

    @property
    def num_workers(self) -> int:
        """Loader processes, as OOGNet's data config has them (augmentation overlaps)."""
        return int(self.cfg.data.num_workers)

    @property
    def base_spec(self) -> dict[str, Any]:
        """What every checkpoint must share with this run to be reused."""
        return {"seed": self.options.seed, "root": str(self.root),
                "train_ids": list(self.train_set.image_ids), "epochs": self.epochs,
                "batch_size": self.batch_size}


def prepare(options: Options) -> Run:
    """Profile, dataset, OOGNet's config and the training budget every model gets."""
    started = datetime.now()
    profile = with_input_size(PROFILES[options.profile_name], options.input_size)
    pretrained = profile.pretrained if options.pretrained is None else options.pretrained
    if options.oognet_lr and any(o.lstrip("+").startswith(f"{OOGNET_LR}=")
                                 for o in options.override):
        raise ValueError(f"--oognet-lr and --override {OOGNET_LR}=... both set OOGNet's "
                         f"learning rate; give one of them")
    out = options.out
    root = resolve_root(options, profile, out)
    overrides = oognet_overrides(options, profile, root, pretrained)
    cfg = compose_run_config(overrides, out / "oognet")
    if pretrained:
        check_weight_files(options, profile, [r for r in ROWS if r.key in options.rows],
                           str(cfg.model.backbone))
    data = build_datamodule(cfg.data, cfg.seed)
    data.setup("fit")
    epochs = int(cfg.model.epochs.rpn) + int(cfg.model.epochs.end_to_end)
    batch_size = int(cfg.data.batch_size)
    n_train = len(data.train_set)
    steps = epochs * math.ceil(n_train / batch_size)
    budget = (f"Training budget of every model: the same {n_train} training images "
              f"(seed {options.seed}, augmentation {'on' if cfg.data.augment else 'off'}), "
              f"{epochs} epochs (OOGNet: {cfg.model.epochs.rpn} RPN + "
              f"{cfg.model.epochs.end_to_end} end-to-end), batch {batch_size}: {steps} "
              f"optimiser steps; {len(data.test_set)} held-out test images; profile "
              f"{options.profile_name}, {profile.input_size} px inputs, "
              f"{'ImageNet' if pretrained else 'random'} initialisation, device "
              f"{options.device}.")
    return Run(options, profile, pretrained, out, options.checkpoint_dir or out / "checkpoints",
               root, overrides, cfg, data.train_set, data.val_set, data.test_set,
               data.class_names(), epochs, batch_size, steps, budget, started)


