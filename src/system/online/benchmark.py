"""Machine time of the online system per trial, by module (``scripts/bench_online.py``).

Counted: the decoders (filtering every sample and deciding every window), the detection
and centroids of the selection, the grasp network of stage 2, and the inverse kinematics
of the trial's poses. Not counted: the simulated human (EEG synthesis, the seconds of
imagery and flashes) and the arm's motion (pybullet's physics), which a real set-up spends
in the world, not on the computer.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from bcirun.cli import RunOutputs
from bcirun.provenance import cpu_model
from bcirun.tables import markdown_table
from system.grasping.perception import SimulatorTruth
from system.grasping.predictors import GroundTruthRectangles, OOGNetPredictor
from system.online.runner import SubjectKit, run_subject_trials
from system.online.session import OnlineSettings
from system.online.user import UserModel

MODULES = ("decoding", "detection", "grasp network", "kinematics")


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The options of ``scripts/bench_online.py``."""
    parser.add_argument("--mi-run", type=Path, default=Path("outputs/online_decoders/mi"))
    parser.add_argument("--p300-run", type=Path, default=Path("outputs/online_decoders/p300"))
    parser.add_argument("--subject", type=int, default=1)
    parser.add_argument("--trials", type=int, default=6)
    parser.add_argument("--oognet", type=Path, default=None,
                        help="exported OOGNet for stage 2 (default: ground-truth rectangles)")
    return parser


def bench_online(args: argparse.Namespace) -> RunOutputs:
    """Run ``args.trials`` trials and report the machine time per trial and module."""
    torch.set_num_threads(2)
    kit = SubjectKit(args.subject, args.mi_run, args.p300_run, OnlineSettings(), UserModel(),
                     args.seed)
    predictor = OOGNetPredictor(args.oognet) if args.oognet else GroundTruthRectangles()
    records, machine = run_subject_trials(kit, args.trials, ["single", "multi-overlapping"],
                                          SimulatorTruth(), predictor, args.seed)
    windows = sum(r.windows for r in records)
    rows = [{"module": m, "s_per_trial": float(np.mean([t[m] for t in machine]))}
            for m in MODULES]
    total = sum(r["s_per_trial"] for r in rows)
    rows.append({"module": "total", "s_per_trial": total})
    per_window = sum(t["decoding"] for t in machine) / max(windows, 1)
    text = (f"Machine time per online trial ({args.trials} trials, subject {args.subject}, "
            f"{cpu_model()}, {torch.get_num_threads()} threads; stage 2: "
            f"{'OOGNet' if args.oognet else 'ground-truth rectangles'}; selection: "
            "simulator truth)\n\n"
            + markdown_table(["module", "s per trial"],
                             [[r["module"], f"{r['s_per_trial']:.4f}"] for r in rows]))
    lines = [f"decoding per window: {per_window * 1000:.2f} ms"]
    lines += [f"{r['module']}: {r['s_per_trial']:.4f} s" for r in rows[:-1]]
    lines.append(f"machine-time: {total:.4f} s per trial")
    return RunOutputs(tables={"bench_online.csv": rows}, texts={"bench_online.md": text},
                      printed=text + "\n\n" + "\n".join(lines),
                      record={"windows": windows, "trials": args.trials})
