"""The online experiment of 4.5.3 with simulated subjects: every method's trials, one log
per trial, and Tables 4.6-4.8 recomputed from the logs (``scripts/online_tables.py``).

The proposed system runs with the decoders of two ``train.py`` runs (``mi_online`` and
``p300_online``: one checkpoint per subject) on EEG its simulated users produce; the two
manual-trajectory baselines (:mod:`~system.online.baselines`) drive the same arm with the
controllers of :mod:`system.control`. ``--from-logs`` recomputes the tables from a run's
``logs/`` without running anything.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from bcirun.cli import RunOutputs
from bcirun.progress import progress_bar
from system.grasping.perception import DetectorPerception, SimulatorTruth
from system.grasping.predictors import GroundTruthRectangles, OOGNetPredictor
from system.grasping.scene import LAYOUTS
from system.online.baselines import run_baseline_trial
from system.online.records import METHODS, EventLog, TrialRecord, read_records
from system.online.runner import SubjectKit, log_path, run_subject_trials, trial_scene
from system.online.session import OnlineSettings
from system.online.tables import failure_counts, markdown, table_4_6, table_4_7, table_4_8
from system.online.user import UserModel


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The options of ``scripts/online_tables.py``."""
    parser.add_argument("--mi-run", type=Path, default=Path("outputs/online_decoders/mi"),
                        help="train.py output of experiment=mi_online (default: %(default)s)")
    parser.add_argument("--p300-run", type=Path, default=Path("outputs/online_decoders/p300"),
                        help="train.py output of experiment=p300_online (default: %(default)s)")
    parser.add_argument("--subjects", type=int, nargs="+", default=list(range(1, 11)),
                        help="simulated subjects (default: 1-10, Table 4.7's ten)")
    parser.add_argument("--trials", type=int, default=12, help="trials per subject and method")
    parser.add_argument("--methods", nargs="+", choices=METHODS, default=list(METHODS))
    parser.add_argument("--layouts", nargs="+", choices=LAYOUTS, default=list(LAYOUTS))
    parser.add_argument("--inattention", type=float, default=UserModel.inattention,
                        help="probability that the user ignores a window (default: %(default)s)")
    parser.add_argument("--detector", type=Path, default=None,
                        help="exported Mask R-CNN for the selection (default: simulator truth)")
    parser.add_argument("--oognet", type=Path, default=None,
                        help="exported OOGNet for stage 2 (default: ground-truth rectangles)")
    parser.add_argument("--from-logs", type=Path, default=None,
                        help="recompute the tables from this run's logs/ and run nothing")
    return parser


def run_methods(args: argparse.Namespace, log_dir: Path) -> list[TrialRecord]:
    """Run every method's trials and write their logs under ``log_dir/<method>/``."""
    settings = OnlineSettings()
    perception = (DetectorPerception.from_path(args.detector) if args.detector
                  else SimulatorTruth())
    predictor = OOGNetPredictor(args.oognet) if args.oognet else GroundTruthRectangles()
    records: list[TrialRecord] = []
    total = len(args.subjects) * args.trials * len(args.methods)
    with progress_bar(total=total, desc="online trials") as bar:
        for method in args.methods:
            for subject in args.subjects:
                if method == "proposed":
                    kit = SubjectKit(subject, args.mi_run, args.p300_run, settings,
                                     UserModel(inattention=args.inattention), args.seed)
                    recs, _ = run_subject_trials(kit, args.trials, args.layouts, perception,
                                                 predictor, args.seed,
                                                 log_dir / method, bar.update)
                    records += recs
                    continue
                for k in range(args.trials):
                    scene = trial_scene(args.layouts, args.seed, subject, k)
                    log = EventLog()
                    try:
                        rec = run_baseline_trial(method, scene, subject, k, np.random.default_rng(
                            [args.seed, subject, k, 3]), log, settings=settings.grasp)
                    finally:
                        scene.close()
                    log.write(log_path(log_dir / method, subject, k))
                    records.append(rec)
                    bar.update()
    return records


def online_tables(args: argparse.Namespace) -> RunOutputs:
    """Run (or read back) the trials and build Tables 4.6-4.8 from their logs."""
    if args.from_logs is not None:
        log_dir = Path(args.from_logs)
        if (log_dir / "logs").is_dir():
            log_dir = log_dir / "logs"
    else:
        log_dir = Path(args.out) / "logs"
        run_methods(args, log_dir)
    paths = sorted(log_dir.glob("*/*.jsonl"))
    if not paths:
        raise FileNotFoundError(f"no trial logs (*/*.jsonl) under {log_dir}")
    records = read_records(paths)  # the tables always come from the logs
    text = markdown(records)
    failures = failure_counts(records)
    return RunOutputs(
        tables={"table_4_6.csv": table_4_6(records), "table_4_7.csv": table_4_7(records),
                "table_4_8.csv": table_4_8(records),
                **({"failures.csv": failures} if failures else {})},
        texts={"tables_4_6_to_4_8.md": text}, printed=text,
        record={"logs": str(log_dir), "trials": len(records)})
