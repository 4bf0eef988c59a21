"""Table 4.5 (thesis 4.7.3, "Physical Evaluation") in simulation: grasp-prediction and
grasp-execution success per object class, single-object and multi-object overlapping
layouts, for each grasp predictor with the detector's masks and with simulator truth.

Per row (predictor x perception), layout and class: ``trials`` trials (thesis: 25) on
scenes generated as the grasp data's generator makes them
(:func:`~system.grasping.scene.generated_scene`, key ``(class, layout, trial)``, so every
row sees the same scenes, and a trial's outcome does not depend on which process runs it:
``--workers`` spreads the trials over processes with the same table). Reported beside all
trials is the thesis' figure, ``draw`` (10)
of them drawn at random (the same draw for every row, from ``default_rng((seed, draw,
class, layout))``).

* grasp-prediction success: the rectangle used passes the rectangle metric (4.7.3: within
  30 deg and Jaccard > 0.25) against the target's annotated rectangles in the same
  look-down frame; a trial that ends before a rectangle is predicted counts as a miss;
* grasp-execution success: the target is lifted and held (:mod:`~system.grasping.trial`);
  failures are counted by reason.

The thesis' 14 objects are not the generator's 17 classes, so its table is printed beside
ours as it stands, and the totals are compared.
"""

from __future__ import annotations

import argparse
import multiprocessing
import time
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import closing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bcirun.cli import RunOutputs
from bcirun.tables import markdown_table
from system.grasping.perception import DetectorPerception, Perception, SimulatorTruth
from system.grasping.predictors import (
    FasterRCNNGRConvNet,
    GraspPredictor,
    GroundTruthRectangles,
    OOGNetPredictor,
)
from system.grasping.scene import CLASS_NAMES, LAYOUTS, generated_scene
from system.grasping.strip import write_frame_strip
from system.grasping.trial import FAILURE_REASONS, TrialResult, run_trial

THESIS_TRIALS, THESIS_DRAWN = 25, 10
DETECTOR = "detector"
PERCEPTIONS = (DETECTOR, SimulatorTruth.name)  # the choices of --perception
PREDICTORS = {"ground-truth": GroundTruthRectangles.name, "oognet": OOGNetPredictor.name,
              "frcnn-grconvnet": FasterRCNNGRConvNet.name}  # the choices of --predictors
#: Table 4.5 of the thesis, out of 10: prediction single, multiple; execution single, multiple.
THESIS_TABLE_4_5: dict[str, tuple[int, int, int, int]] = {
    "Banana": (10, 10, 10, 10), "Headphone": (10, 10, 9, 9), "Can": (10, 10, 10, 10),
    "Stapler": (10, 10, 10, 10), "Spectacle": (10, 10, 10, 10), "Spoon": (10, 9, 10, 9),
    "Box": (10, 10, 10, 10), "Mask": (9, 9, 9, 8), "Apple": (10, 10, 10, 10),
    "Mouse": (10, 10, 10, 10), "Torch": (9, 9, 9, 10), "Glue Stick": (10, 10, 10, 10),
    "Mobile Charger": (10, 9, 10, 9), "Battery Box": (10, 10, 10, 10),
}
#: The thesis' "Total" row (%), in the same order.
THESIS_TOTALS_PCT = (98.6, 97.1, 97.8, 96.4)


@dataclass(frozen=True)
class RowSpec:
    """One row of predictor and perception; ``build`` makes both (loading checkpoints)."""

    predictor: str
    perception: str
    build: Callable[[], tuple[GraspPredictor, Perception]]

    @property
    def name(self) -> str:
        return f"{self.predictor} / {self.perception}"


@dataclass(frozen=True)
class Outcome:
    """What the table keeps of a trial."""

    predicted: bool
    executed: bool
    reason: str | None
    wall_s: float


def row_specs(args: argparse.Namespace) -> tuple[list[RowSpec], list[str]]:
    """The rows whose checkpoints were given, and a reason for each row left out."""
    rows, skipped = [], []
    detector = args.detector
    wanted = args.perception or list(PERCEPTIONS)

    def perceptions() -> list[tuple[str, Callable[[], Perception]]]:
        out: list[tuple[str, Callable[[], Perception]]] = []
        if detector is not None and DETECTOR in wanted:
            out.append((DetectorPerception.name, lambda: DetectorPerception.from_path(detector)))
        if SimulatorTruth.name in wanted:
            out.append((SimulatorTruth.name, SimulatorTruth))
        return out

    if detector is None and DETECTOR in wanted:
        skipped.append("every Mask R-CNN row: no --detector checkpoint given")
    predictors: list[tuple[str, Callable[[], GraspPredictor] | None, str]] = [
        (GroundTruthRectangles.name, GroundTruthRectangles, ""),
        (OOGNetPredictor.name,
         (lambda: OOGNetPredictor(args.oognet)) if args.oognet else None,
         "no --oognet model file given"),
        (FasterRCNNGRConvNet.name,
         (lambda: FasterRCNNGRConvNet(args.frcnn, args.grconvnet))
         if args.frcnn and args.grconvnet else None,
         "needs both --frcnn and --grconvnet checkpoints"),
    ]
    chosen = [PREDICTORS[k] for k in args.predictors] if args.predictors else list(
        PREDICTORS.values())
    for pname, make_predictor, why in predictors:
        if pname not in chosen:
            continue
        if make_predictor is None:
            skipped.append(f"{pname} rows: {why}")
            continue
        for cname, make_perception in perceptions():
            rows.append(RowSpec(pname, cname, lambda p=make_predictor, c=make_perception:
                                (p(), c())))
    return rows, skipped


def drawn(seed: int, n_trials: int, n_draw: int, class_index: int, layout_index: int
          ) -> np.ndarray:
    """The ``n_draw`` trial indices of 4.7.3's "10 chosen randomly from the original 25"."""
    rng = np.random.default_rng((seed, n_draw, class_index, layout_index))
    return np.sort(rng.choice(n_trials, size=min(n_draw, n_trials), replace=False))


def run_one(predictor: GraspPredictor, perception: Perception, layout: str, class_name: str,
            trial: int, seed: int, record_views: bool = False) -> TrialResult:
    """Trial ``trial`` of the (layout, class) cell on its generated scene; with
    ``record_views`` the observer's views are kept (for a frame strip)."""
    key = (CLASS_NAMES.index(class_name), LAYOUTS.index(layout))
    scene = generated_scene(layout, class_name, seed, (*key, trial))
    try:
        return run_trial(scene, perception, predictor, record_views=record_views,
                         rng=np.random.default_rng((seed, *key, trial)))
    finally:
        scene.close()


def outcome(predictor: GraspPredictor, perception: Perception, layout: str, class_name: str,
            trial: int, seed: int) -> Outcome:
    """What the table keeps of :func:`run_one`."""
    start = time.perf_counter()
    r = run_one(predictor, perception, layout, class_name, trial, seed)
    return Outcome(bool(r.prediction_correct), r.success, r.reason,
                   time.perf_counter() - start)


Task = tuple[int, str, str, int]  # row index, layout, class, trial
_worker: dict[str, Any] = {}


def _init_worker(args: argparse.Namespace) -> None:
    """A trial process: one torch thread, the rows' specs; models load on first use."""
    import torch  # loaded by the detector and the networks anyway

    torch.set_num_threads(1)
    _worker.update(args=args, specs=row_specs(args)[0], built={})


def _built_row(i: int, args: argparse.Namespace) -> tuple[GraspPredictor, Perception]:
    """Row ``i``'s predictor and perception, loaded once per process."""
    if _worker.get("args") is not args:
        _init_worker(args)
    built = _worker["built"]
    if i not in built:
        built[i] = _worker["specs"][i].build()
    return built[i]


def _worker_outcome(task: Task) -> Outcome:
    i, layout, cname, t = task
    args = _worker["args"]
    return outcome(*_built_row(i, args), layout, cname, t, args.seed)


def outcomes(tasks: list[Task], args: argparse.Namespace) -> Iterator[Outcome]:
    """The tasks' outcomes in order, run here (``args.workers`` 1) or by that many
    processes (forked, so nothing is imported again)."""
    if args.workers == 1:
        _init_worker(args)
        yield from map(_worker_outcome, tasks)
        return
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("fork" if "fork" in methods else None)
    with ctx.Pool(args.workers, initializer=_init_worker, initargs=(args,)) as pool:
        yield from pool.imap(_worker_outcome, tasks)
        pool.close()
        pool.join()


def _frac(outcomes: list[Outcome], attr: str, pick: np.ndarray | None = None) -> str:
    chosen = outcomes if pick is None else [outcomes[i] for i in pick]
    return f"{sum(getattr(o, attr) for o in chosen)}/{len(chosen)}"


def _pct(outcomes: list[Outcome], attr: str) -> str:
    return f"{100.0 * sum(getattr(o, attr) for o in outcomes) / max(len(outcomes), 1):.1f}%"


def table_4_5(args: argparse.Namespace) -> RunOutputs:
    """Run every available row over ``args.classes`` x ``args.layouts`` (see the module
    docstring); write strips of one successful and one failed trial per layout of the first
    row into ``args.strips`` if given."""
    specs, skipped = row_specs(args)
    for reason in skipped:
        print(f"skipped: {reason}")
    classes = args.classes or list(CLASS_NAMES)
    layouts = args.layouts or list(LAYOUTS)
    if args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    csv_rows, texts, blocks, reason_rows = [], {}, [], []
    start = time.perf_counter()
    tasks = [(i, layout, cname, t) for i in range(len(specs)) for layout in layouts
             for cname in classes for t in range(args.trials)]
    with closing(outcomes(tasks, args)) as results:
        for spec in specs:
            cells: dict[tuple[str, str], list[Outcome]] = {}
            for layout in layouts:
                for cname in classes:
                    cell = [next(results) for _ in range(args.trials)]
                    cells[(layout, cname)] = cell
                    pick = drawn(args.seed, args.trials, args.draw, CLASS_NAMES.index(cname),
                                 LAYOUTS.index(layout))
                    reasons = Counter(o.reason for o in cell if o.reason)
                    csv_rows.append({
                        "row": spec.name, "layout": layout, "class": cname,
                        "trials": len(cell),
                        "prediction_success": sum(o.predicted for o in cell),
                        f"prediction_success_{len(pick)}_drawn": sum(cell[i].predicted
                                                                      for i in pick),
                        "execution_success": sum(o.executed for o in cell),
                        f"execution_success_{len(pick)}_drawn": sum(cell[i].executed
                                                                     for i in pick),
                        **{f"failed: {r}": reasons.get(r, 0) for r in FAILURE_REASONS},
                        "mean_trial_s": round(float(np.mean([o.wall_s for o in cell])), 2)})
                    print(f"{spec.name} | {layout} | {cname}: execution "
                          f"{_frac(cell, 'executed')}, prediction "
                          f"{_frac(cell, 'predicted')}", flush=True)
            blocks.append(_row_block(spec.name, cells, classes, layouts, args))
            for layout in layouts:
                every = [o for c in classes for o in cells[(layout, c)]]
                counts = Counter(o.reason for o in every if o.reason)
                reason_rows.append([spec.name, layout, len(every),
                                    *[counts.get(r, 0) for r in FAILURE_REASONS]])
            if args.strips is not None and spec is specs[0]:
                _write_strips(Path(args.strips), *_built_row(0, args), cells, args)
    elapsed = time.perf_counter() - start
    thesis = [[name, *(f"{v}/10" for v in values)] for name, values in THESIS_TABLE_4_5.items()]
    thesis.append(["Total", *(f"{v}%" for v in THESIS_TOTALS_PCT)])
    thesis_md = markdown_table(["Thesis object", "Prediction single", "Prediction multiple",
                                "Execution single", "Execution multiple"], thesis)
    reasons_md = markdown_table(["Row", "Layout", "Trials", *FAILURE_REASONS], reason_rows)
    text = "\n\n".join([*blocks, "Failure reasons (all trials of all classes):", reasons_md,
                        "Thesis Table 4.5 (10 of 25 trials per object, real robot):",
                        thesis_md, *(f"Skipped: {s}" for s in skipped),
                        f"Wall time: {elapsed:.0f} s"]) + "\n"
    texts["table_4_5.md"] = text
    tables = {"table_4_5_thesis.csv": [
        {"object": n, "prediction_single_of_10": v[0], "prediction_multiple_of_10": v[1],
         "execution_single_of_10": v[2], "execution_multiple_of_10": v[3]}
        for n, v in THESIS_TABLE_4_5.items()]}
    if csv_rows:
        tables["table_4_5.csv"] = csv_rows
    return RunOutputs(tables=tables, texts=texts, printed=text,
                      record={"wall_s": round(elapsed, 1), "skipped": skipped,
                              "rows": [s.name for s in specs]})


def _row_block(name: str, cells: dict[tuple[str, str], list[Outcome]], classes: list[str],
               layouts: list[str], args: argparse.Namespace) -> str:
    """One row's per-class table: prediction and execution per layout, all trials and the
    drawn ones, with the total and the thesis' total."""
    header = ["Class"]
    for what in ("Prediction", "Execution"):
        for layout in layouts:
            header += [f"{what} {layout} (all)", f"{what} {layout} ({args.draw} drawn)"]
    lines = []
    for cname in classes:
        line = [cname]
        for attr in ("predicted", "executed"):
            for layout in layouts:
                o = cells[(layout, cname)]
                pick = drawn(args.seed, args.trials, args.draw, CLASS_NAMES.index(cname),
                             LAYOUTS.index(layout))
                line += [_frac(o, attr), _frac(o, attr, pick)]
        lines.append(line)
    total, thesis = ["Total"], ["Thesis total (Table 4.5)"]
    for k, attr in enumerate(("predicted", "executed")):
        for layout in layouts:
            every = [o for c in classes for o in cells[(layout, c)]]
            picked = [cells[(layout, c)][i] for c in classes for i in drawn(
                args.seed, args.trials, args.draw, CLASS_NAMES.index(c), LAYOUTS.index(layout))]
            total += [_pct(every, attr), _pct(picked, attr)]
            thesis += ["", f"{THESIS_TOTALS_PCT[2 * k + LAYOUTS.index(layout)]}%"]
    return f"{name}:\n\n" + markdown_table(header, [*lines, total, thesis])


def _write_strips(folder: Path, predictor: GraspPredictor, perception: Perception,
                  cells: dict[tuple[str, str], list[Outcome]], args: argparse.Namespace
                  ) -> None:
    """A frame strip of the first successful and the first failed trial of each layout."""
    for layout in dict.fromkeys(layout for layout, _ in cells):
        for want, label in ((True, "success"), (False, "failure")):
            hit = next(((c, t) for (lay, c), outs in cells.items() if lay == layout
                        for t, o in enumerate(outs) if o.executed == want), None)
            if hit is None:
                print(f"no {label} in the {layout} trials: no strip")
                continue
            result = run_one(predictor, perception, layout, hit[0], hit[1], args.seed,
                             record_views=True)
            path = folder / f"{layout}_{label}_{hit[0]}_trial{hit[1]}.png"
            write_frame_strip(result, path)
            print(f"strip: {path}")


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The options of ``scripts/table_4_5.py`` beside ``--out`` and ``--seed``."""
    parser.add_argument("--trials", type=int, default=THESIS_TRIALS,
                        help=f"trials per class and layout (thesis: {THESIS_TRIALS})")
    parser.add_argument("--draw", type=int, default=THESIS_DRAWN,
                        help=f"trials drawn at random for the thesis' figure ({THESIS_DRAWN})")
    parser.add_argument("--classes", nargs="+", choices=CLASS_NAMES, default=None,
                        help="object classes (default all 17 of the generator)")
    parser.add_argument("--layouts", nargs="+", choices=LAYOUTS, default=None,
                        help="layouts (default both)")
    parser.add_argument("--detector", type=Path, default=None,
                        help="Mask R-CNN checkpoint (maskrcnn.pt) for the detector rows")
    parser.add_argument("--oognet", type=Path, default=None,
                        help="exported OOGNet (oognet.torchscript.pt) or its checkpoint")
    parser.add_argument("--frcnn", type=Path, default=None,
                        help="Faster R-CNN checkpoint of scripts/table_4_4.py (detector.pt)")
    parser.add_argument("--grconvnet", type=Path, default=None,
                        help="GR-ConvNet checkpoint of scripts/table_4_4.py")
    parser.add_argument("--perception", nargs="+", choices=PERCEPTIONS, default=None,
                        help="the perceptions of the rows: the --detector's masks, "
                             "simulator truth (default both)")
    parser.add_argument("--predictors", nargs="+", choices=list(PREDICTORS), default=None,
                        help="the grasp predictors of the rows (default every one whose "
                             "checkpoints are given)")
    parser.add_argument("--workers", type=int, default=1,
                        help="processes that run trials (one torch thread each; the table "
                             "is the same for any value)")
    parser.add_argument("--strips", type=Path, default=None,
                        help="folder for frame strips of one successful and one failed "
                             "trial per layout (first row)")
    return parser
