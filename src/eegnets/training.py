"""Training and evaluation of an EEG decoder from a Hydra config, within subject or
leaving one subject out (``splits``).

Before any training it checks that every held-out unit and its training part hold every
class (``splits.resolve_protocol``: an error, or with ``data.split.on_missing_class=
stratified`` stratified folds for that subject). ``runs: null`` gives one run per held-out
unit (``splits.resolve_runs``). For every subject and every run (a held-out session or fold;
under ``loso`` the subject is the held-out one and runs are seeds) it fits the projection on
the training trials, trains
the CNN with Lightning, keeps the best checkpoint (lowest validation loss), tests it, and
times single-trial inference. Results go to the run directory: ``metrics.csv`` (one row per
subject x run), ``subjects.csv`` and ``results.md`` (Table 4.2 layout),
``confusion_matrix.png``/``.csv`` and ``checkpoints/``.
"""

from __future__ import annotations

import logging
import warnings
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import lightning as L
import numpy as np
from hydra.utils import instantiate
from lightning.pytorch.callbacks import ModelCheckpoint
from lightning.pytorch.loggers import Logger
from omegaconf import DictConfig, OmegaConf
from tqdm.auto import tqdm

from bcirun.checkpoint_io import AtomicCheckpointIO
from bcirun.files import atomic_write_text
from bcirun.optim import make_optimizer
from bcirun.tables import write_csv
from eegnets.datamodule import EEGDataModule
from eegnets.decoder import EEGDecoder, inference_time_s
from eegnets.epochs import Paradigm, SubjectEpochs, evaluation_units, load_subject_epochs
from eegnets.metrics import scores_from_confusion
from eegnets.reporting import plot_confusion, subject_table_markdown, summarize_subjects
from eegnets.splits import held_out_units, resolve_protocol, resolve_runs, run_seed

log = logging.getLogger(__name__)


@dataclass
class ExperimentResult:
    """Rows per (subject, run), per-subject summary and the summed confusion matrix."""

    rows: list[dict]
    summary: list[dict]
    confusion: np.ndarray
    class_names: list[str]
    table: str

    @property
    def objective(self) -> float:
        """The run's scalar for ``train.py`` and sweeps: the mean CA over subjects (%)."""
        return self.summary[-1]["ca"]


def quiet_lightning() -> None:
    """Silence Lightning's per-fit banners; a run of 50 fits would drown the table."""
    for name in ("lightning.pytorch", "lightning.fabric", "lightning"):
        logging.getLogger(name).setLevel(logging.WARNING)
    warnings.filterwarnings("ignore", ".*does not have many workers.*")
    warnings.filterwarnings("ignore", ".*GPU available but not used.*")
    warnings.filterwarnings("ignore", ".*Checkpoint directory .* exists and is not empty.*")
    warnings.filterwarnings("ignore", ".*treespec, LeafSpec.*")  # Lightning vs torch 2.14


def _logger(cfg_logger: DictConfig | None, subject: int, run: int) -> Logger | bool:
    """The configured logger for one fit (``False``: none); W&B takes one run name."""
    if cfg_logger is None or not cfg_logger.get("_target_"):
        return False
    if "Wandb" in cfg_logger._target_:
        return instantiate(cfg_logger, name=f"sub-{subject:02d}_run-{run}")
    return instantiate(cfg_logger, name=f"sub-{subject:02d}", version=f"run-{run}")


def fit_and_test(cfg: DictConfig, epochs: SubjectEpochs, run: int, output_dir: Path,
                 protocol: str | None = None) -> dict:
    """Train and test one decoder for ``epochs.subject`` on run ``run`` of ``protocol``
    (``None``: ``cfg.data.split.protocol``); returns its row."""
    seed = run_seed(cfg.seed, epochs.subject, run)
    L.seed_everything(seed, workers=True, verbose=False)
    split = cfg.data.split
    protocol = protocol or split.protocol
    dm = EEGDataModule(epochs, instantiate(cfg.model.projection), protocol=protocol,
                       run=run, n_folds=split.n_folds, val_fraction=split.val_fraction,
                       batch_size=cfg.data.batch_size, seed=seed,
                       num_workers=cfg.data.num_workers, split_seed=cfg.seed)
    dm.setup("fit")
    decoder = EEGDecoder(
        ch_names=epochs.ch_names, class_names=epochs.class_names, sfreq=epochs.sfreq,
        n_times=dm.n_times, n_components=dm.n_components,
        net=OmegaConf.to_container(cfg.model.net, resolve=True),
        optimizer=partial(make_optimizer,
                          **OmegaConf.to_container(cfg.model.optimizer, resolve=True)),
        reject_threshold=cfg.data.reject_threshold,
        class_weights=dm.class_weights() if cfg.data.balance_classes else None,
        paradigm=OmegaConf.to_container(cfg.data.paradigm, resolve=True))
    decoder.set_projection(dm.projection.filters_, dm.projection.offset_)
    ckpt = ModelCheckpoint(dirpath=output_dir / "checkpoints",
                           filename=f"sub-{epochs.subject:02d}_run-{run}",
                           monitor="val_loss", mode="min", save_top_k=1,
                           enable_version_counter=False)
    trainer = instantiate(cfg.trainer, callbacks=[ckpt],
                          logger=_logger(cfg.get("logger"), epochs.subject, run),
                          plugins=[AtomicCheckpointIO()], default_root_dir=str(output_dir))
    trainer.fit(decoder, datamodule=dm)
    best = ckpt.best_model_path or None  # None under fast_dev_run (no checkpointing)
    trainer.test(decoder, datamodule=dm, ckpt_path=best, verbose=False)
    scores = scores_from_confusion(decoder.test_confusion_)
    ct = inference_time_s(decoder.cpu(), epochs.X[dm.test_idx])
    held_out = (int(epochs.session[dm.test_idx][0]) if protocol == "session"
                else epochs.subject if protocol == "loso" else run % split.n_folds)
    return {"subject": epochs.subject, "run": run, "seed": seed, "protocol": protocol,
            "held_out": held_out,
            "n_fit": len(dm.fit_idx), "n_val": len(dm.val_idx), "n_test": len(dm.test_idx),
            **scores.as_dict(), "ct_s": ct, "checkpoint": best or "",
            "confusion": decoder.test_confusion_}


def _plan_text(plan: list[tuple[SubjectEpochs, str, int]], n_subjects: int) -> str:
    """"10 subjects x 5 runs (session)", with ranges and fall-backs where subjects differ."""
    counts = sorted({runs for *_, runs in plan})
    runs = str(counts[0]) if len(counts) == 1 else f"{counts[0]}-{counts[-1]}"
    protocols = sorted({protocol for _, protocol, _ in plan})
    fell_back = [e.subject for e, protocol, _ in plan if protocol == "kfold"]
    how = protocols[0] if len(protocols) == 1 else (
        f"{'/'.join(p for p in protocols if p != 'kfold')}; stratified folds for subject(s) "
        f"{fell_back}")
    return f"{n_subjects} subjects x {runs} runs ({how})"


def run_experiment(cfg: DictConfig, output_dir: Path) -> ExperimentResult:
    """Every subject x run of ``cfg``; writes the tables and the figure into ``output_dir``."""
    quiet_lightning()
    source = instantiate(cfg.data.source)
    paradigm = Paradigm.from_config(cfg.data.paradigm)
    subjects = list(cfg.data.subjects) if cfg.data.subjects else source.subjects
    split = cfg.data.split
    units = evaluation_units([load_subject_epochs(source, s, paradigm) for s in tqdm(
        subjects, desc="data", unit="subject")], split.protocol)
    plan = []  # (epochs, protocol, runs) per unit, all checked before the first fit
    for epochs in units:
        protocol = resolve_protocol(epochs, split.protocol, split.n_folds,
                                    split.on_missing_class, cfg.seed)
        runs = resolve_runs(cfg.runs, held_out_units(epochs, protocol, split.n_folds),
                            epochs.subject)
        plan.append((epochs, protocol, runs))
    rows: list[dict] = []
    bar = tqdm(total=sum(runs for *_, runs in plan), desc=cfg.experiment_name, unit="fit")
    for epochs, protocol, runs in plan:
        subject = epochs.subject
        for run in range(runs):
            bar.set_postfix_str(f"sub-{subject:02d} run {run}")
            rows.append(fit_and_test(cfg, epochs, run, output_dir, protocol))
            bar.set_postfix_str(f"sub-{subject:02d} CA {rows[-1]['ca']:.1f}%")
            bar.update()
    bar.close()
    confusion = sum(r.pop("confusion") for r in rows)
    summary = summarize_subjects(rows)
    reference = OmegaConf.to_container(cfg.reference, resolve=True) if cfg.get(
        "reference") else None
    title = f"{cfg.model.name} on {cfg.data.name}: {_plan_text(plan, len(subjects))}"
    table = subject_table_markdown(summary, title, reference)
    write_csv(output_dir / "metrics.csv", rows)
    write_csv(output_dir / "subjects.csv", summary)
    atomic_write_text(output_dir / "results.md", table)
    class_names = list(paradigm.classes)
    cols = class_names + ["rejected"]
    write_csv(output_dir / "confusion_matrix.csv",
              [{"true": c, **dict(zip(cols, map(int, confusion[i]), strict=True))}
               for i, c in enumerate(class_names)])
    plot_confusion(confusion, class_names, output_dir / "confusion_matrix.png", title,
                   show_rejected=cfg.data.reject_threshold is not None)
    return ExperimentResult(rows, summary, confusion, class_names, table)
