"""Thesis Table 4.4 (4.7.3): OOGNet against Faster R-CNN + dense grasp models, mAPg and fps.

    python scripts/table_4_4.py                                    # CPU profile
    python scripts/table_4_4.py --root data/grasp_sim --checkpoint-dir outputs/table_4_4/ckpt
    python scripts/table_4_4.py --profile full --weights-dir data/weights   # thesis sizes, GPU
    python scripts/table_4_4.py --tiny                             # wiring check, < 1 min

Rows, budget, learning-rate choice and timing: :mod:`oognet.evaluation.table_4_4`; profiles
(``cpu``: ResNet-18 variants, 128 px, random starts; ``full``: thesis sizes, 224 px, ImageNet
weights from ``--weights-dir``; ``--tiny``: 2 training images, 1 + 1 epochs):
:mod:`oognet.evaluation.profiles`. Writes into ``--out`` (default
``outputs/table_4_4/<date_time>``): ``table_4_4.csv``, ``table_4_4.md``, ``settings.json``
(seed, arguments, profile, budget, image ids, package versions, CPU, the code's commit,
SHA-256s of the annotations and images), ``run.json``, ``predictions.png``,
``angle_errors.png``, ``oognet/`` (OOGNet's run folder; ``oognet_lr<rate>/`` per rate) and,
unless ``--checkpoint-dir`` names another folder, ``checkpoints/``, whose models are loaded
instead of trained when they were trained with the same settings.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from datetime import datetime
from pathlib import Path

import torch

from bcirun.cli import RunOutputs, script_parser, write_outputs
from oognet.evaluation.profiles import ROWS
from oognet.evaluation.table_4_4 import table_4_4
from oognet.evaluation.table_4_4_setup import Options

ROOT = Path(__file__).resolve().parents[1]


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    started = datetime.now().strftime("%Y-%m-%d_%H-%M-%S")
    ap = script_parser(__doc__, ROOT / "outputs" / "table_4_4" / started)
    ap.add_argument("--profile", choices=("cpu", "full"), default="cpu")
    ap.add_argument("--tiny", action="store_true", help="a seconds-long wiring check")
    ap.add_argument("--root", type=Path, help="grasp dataset folder (default: data/grasp_sim "
                    "if present, else one rendered with oognet.sim)")
    ap.add_argument("--n-images", type=int, help="images to render when there is no dataset")
    ap.add_argument("--checkpoint-dir", type=Path, help="load trained models from here when "
                    "present, save new ones here (default: OUT/checkpoints)")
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


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    command = [sys.argv[0], *(sys.argv[1:] if argv is None else argv)]
    result = table_4_4(Options(**vars(args), data_dir=ROOT / "data", command=command))
    write_outputs(result.write(), RunOutputs(printed="\n" + result.table), args)


if __name__ == "__main__":
    warnings.filterwarnings("ignore", ".*does not have many workers.*")
    main()
