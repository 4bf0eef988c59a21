"""Training and evaluation of an EEG decoder from a Hydra config, within subject or
leaving one subject out (``splits``).

Before any training it checks that every held-out unit and its training part hold every
class (``splits.resolve_protocol``: an error, or with ``data.split.on_missing_class=
stratified`` stratified folds for that subject). ``runs: null`` gives one run per held-out
unit (``splits.resolve_runs``). ``model.align``, ``model.ensemble``, ``model.crop_s`` and
``model.pretrain`` are the small-data options of ``eegnets.small_data`` (off by default).
For every subject and every run (a held-out session or fold; under ``loso`` the subject is
the held-out one and runs are seeds) it fits the projection on the training trials, trains
the CNN with Lightning, keeps the best checkpoint (lowest validation loss), tests it, and
times single-trial inference. Results go to the run directory: ``metrics.csv`` (one row per
subject x run), ``subjects.csv`` and ``results.md`` (Table 4.2 layout),
``confusion_matrix.png``/``.csv`` and ``checkpoints/`` (with ``sub-<s>_pretrain.ckpt``
under ``model.pretrain``).
"""

from __future__ import annotations

import logging
import warnings
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
import torch
from hydra.utils import instantiate
from lightning.pytorch.callbacks import EarlyStopping, ModelCheckpoint
from lightning.pytorch.loggers import Logger
from lightning.pytorch.utilities import rank_zero_only
from omegaconf import DictConfig, OmegaConf

from bcirun.checkpoint_io import AtomicCheckpointIO
from bcirun.files import atomic_write_text
from bcirun.optim import make_optimizer
from bcirun.progress import progress_bar
from bcirun.tables import write_csv
from eegnets.datamodule import EEGDataModule
from eegnets.decoder import EEGDecoder, inference_time_s
from eegnets.epochs import Paradigm, SubjectEpochs, evaluation_units, load_subject_epochs
from eegnets.metrics import balanced_accuracy, confusion_matrix, roc_auc, scores_from_confusion
from eegnets.projections import SpatialProjection
from eegnets.reporting import plot_confusion, subject_table_markdown, summarize_subjects
from eegnets.small_data import PRETRAIN_METHODS, align_epochs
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


def _logger(cfg_logger: DictConfig | None, subject: int, version: str) -> Logger | bool:
    """The configured logger for one fit (``False``: none), its logs under
    ``sub-<subject>/<version>``; W&B takes one run name."""
    if cfg_logger is None or not cfg_logger.get("_target_"):
        return False
    if "Wandb" in cfg_logger._target_:
        return instantiate(cfg_logger, name=f"sub-{subject:02d}_{version}")
    return instantiate(cfg_logger, name=f"sub-{subject:02d}", version=version)


@dataclass
class Pretrained:
    """A decoder pre-trained on the other subjects (``model.pretrain``): its fitted
    projection and its weights (best validation loss on the other subjects' trials)."""

    projection: SpatialProjection
    state_dict: dict[str, Any]
    n_trials: int


def _fit_member(cfg: DictConfig, epochs: SubjectEpochs, run: int, output_dir: Path,
                protocol: str, seed: int, member: int = 0, pretrained: Pretrained | None = None,
                version: str | None = None, max_epochs: int | None = None,
                weight_decay: float | None = None
                ) -> tuple[EEGDecoder, EEGDataModule, L.Trainer, str | None]:
    """Train ensemble member ``member`` (0: the only one of a plain run) of run ``run`` with
    ``seed``; returns it, its data module, its trainer and its best checkpoint (lowest
    validation loss; ``None`` under fast_dev_run). With ``pretrained`` the decoder starts
    from its weights and keeps its projection (fine-tuning). Checkpoint and logs are named
    ``sub-<subject>_<version>``, by default ``run-<run>`` (ensemble member ``k`` > 0:
    ``run-<run>_member-<k>``); ``max_epochs`` and ``weight_decay`` replace
    ``trainer.max_epochs`` and ``model.optimizer.weight_decay``. With
    ``model.early_stopping_patience`` N a fit stops after N epochs without a lower
    validation loss."""
    version = version or f"run-{run}" + (f"_member-{member}" if member else "")
    name = f"sub-{epochs.subject:02d}_{version}"
    L.seed_everything(seed, workers=True, verbose=False)
    split = cfg.data.split
    crop_s = cfg.model.get("crop_s")
    projection = instantiate(cfg.model.projection) if pretrained is None else (
        pretrained.projection)
    dm = EEGDataModule(epochs, projection, protocol=protocol,
                       run=run, n_folds=split.n_folds, val_fraction=split.val_fraction,
                       batch_size=cfg.data.batch_size, seed=seed,
                       num_workers=cfg.data.num_workers, split_seed=cfg.seed,
                       crop_samples=None if crop_s is None else int(round(crop_s * epochs.sfreq)),
                       n_crops=int(cfg.model.get("n_crops") or 1),
                       fit_projection=pretrained is None)
    dm.setup("fit")
    decoder = EEGDecoder(
        ch_names=epochs.ch_names, class_names=epochs.class_names, sfreq=epochs.sfreq,
        n_times=dm.n_times, n_components=dm.n_components,
        net=OmegaConf.to_container(cfg.model.net, resolve=True),
        optimizer=partial(make_optimizer, **{
            **OmegaConf.to_container(cfg.model.optimizer, resolve=True),
            **({} if weight_decay is None else {"weight_decay": weight_decay})}),
        reject_threshold=cfg.data.reject_threshold,
        class_weights=dm.class_weights() if cfg.data.balance_classes else None,
        paradigm=OmegaConf.to_container(cfg.data.paradigm, resolve=True))
    decoder.set_projection(dm.projection.filters_, dm.projection.offset_)
    if pretrained is not None:  # this subject's class weights stay
        weights = {k: v for k, v in pretrained.state_dict.items() if k != "class_weights"}
        decoder.load_state_dict(weights, strict=False)
    ckpt = ModelCheckpoint(dirpath=output_dir / "checkpoints", filename=name,
                           monitor="val_loss", mode="min", save_top_k=1,
                           enable_version_counter=False)
    patience = cfg.model.get("early_stopping_patience")
    stop = [] if patience is None else [EarlyStopping("val_loss", patience=int(patience))]
    epochs_override = {} if max_epochs is None else {"max_epochs": max_epochs}
    trainer = instantiate(cfg.trainer, callbacks=[ckpt, *stop], **epochs_override,
                          logger=_logger(cfg.get("logger"), epochs.subject, version),
                          plugins=[AtomicCheckpointIO()], default_root_dir=str(output_dir))
    trainer.fit(decoder, datamodule=dm)
    return decoder, dm, trainer, ckpt.best_model_path or None


def pretrain_on_others(cfg: DictConfig, units: list[SubjectEpochs], index: int,
                       output_dir: Path) -> Pretrained:
    """``model.pretrain: other_subjects``: the decoder of subject ``units[index]`` before
    its own trials are seen. The projection and the CNN are fitted on every trial of the
    other subjects (their validation share drawn from them; ``model.pretrain_epochs``
    epochs, best validation loss kept), so a test fold of this subject never reaches them;
    ``fit_and_test`` then fine-tunes the CNN on this subject's fitting trials."""
    pooled = evaluation_units(units, "loso")[index]   # held out: units[index].subject
    subject = units[index].subject
    n_epochs = int(cfg.model.get("pretrain_epochs") or cfg.trainer.max_epochs)
    decoder, dm, _, best = _fit_member(
        cfg, pooled, 0, output_dir, "loso", run_seed(cfg.seed, subject, -1),
        version="pretrain", max_epochs=n_epochs)
    state = (torch.load(best, weights_only=False)["state_dict"] if best
             else decoder.state_dict())
    return Pretrained(dm.projection, state, len(dm.fit_idx))


def _fit_tuned(cfg: DictConfig, epochs: SubjectEpochs, run: int, output_dir: Path,
               protocol: str, seed: int, pretrained: Pretrained | None
               ) -> tuple[EEGDecoder, EEGDataModule, L.Trainer, str | None, float]:
    """:func:`_fit_member` 0 and its weight decay. With ``model.tune_weight_decay`` (a list)
    one fit per value on the same fitting / validation split (same seed; checkpoints
    ``run-<run>_wd-<value>``), the one with the lowest validation loss kept: the weight
    decay is tuned on the training part's validation share, never on the test fold."""
    grid = cfg.model.get("tune_weight_decay")
    if not grid:
        return (*_fit_member(cfg, epochs, run, output_dir, protocol, seed,
                             pretrained=pretrained), float(cfg.model.optimizer.weight_decay))
    fits = []
    for wd in map(float, grid):
        fit = _fit_member(cfg, epochs, run, output_dir, protocol, seed, pretrained=pretrained,
                          version=f"run-{run}_wd-{wd:g}", weight_decay=wd)
        score = fit[2].checkpoint_callback.best_model_score
        fits.append((float("inf") if score is None else float(score), wd, fit))
    _, wd, fit = min(fits, key=lambda f: f[0])
    return (*fit, wd)


def fit_and_test(cfg: DictConfig, epochs: SubjectEpochs, run: int, output_dir: Path,
                 protocol: str | None = None, pretrained: Pretrained | None = None) -> dict:
    """Train and test one decoder for ``epochs.subject`` on run ``run`` of ``protocol``
    (``None``: ``cfg.data.split.protocol``), from ``pretrained`` where given
    (:func:`pretrain_on_others`); returns its row.

    ``model.ensemble`` K > 1 (``eegnets.small_data``) trains K decoders on the same test
    split (member k seeded ``seed + 1_000_003 k``, which also draws its validation share),
    averages their class probabilities on the test trials and decides once; member 0 is
    the plain decoder and keeps its checkpoint name. With ``model.crop_s`` a test trial's
    probabilities are the mean over its sliding crops (and members). With
    ``model.tune_weight_decay`` member 0's weight decay is chosen by :func:`_fit_tuned`
    (the row's ``weight_decay``) and the other members use it."""
    seed = run_seed(cfg.seed, epochs.subject, run)
    split = cfg.data.split
    protocol = protocol or split.protocol
    n_members = int(cfg.model.get("ensemble") or 1)
    if n_members < 1:
        raise ValueError(f"model.ensemble must be >= 1 (or null), got {n_members}")
    decoder, dm, trainer, best, weight_decay = _fit_tuned(cfg, epochs, run, output_dir,
                                                          protocol, seed, pretrained)
    if n_members == 1 and dm.crop_samples is None:
        trainer.test(decoder, datamodule=dm, ckpt_path=best, verbose=False)
        confusion = decoder.test_confusion_
        true, target_prob = decoder.test_true_, decoder.test_target_prob_
        ct = inference_time_s(decoder.cpu(), epochs.X[dm.test_idx])
    else:
        members = [(decoder, best)] + [
            _fit_member(cfg, epochs, run, output_dir, protocol, seed + 1_000_003 * k, k,
                        pretrained=pretrained, weight_decay=weight_decay)[::3]
            for k in range(1, n_members)]
        X_test = dm.examples(dm.test_idx)[0]  # (n x crops, C, T'), an epoch's crops together
        n_views = n_members * (dm.n_crops if dm.crop_samples is not None else 1)
        probs, ct = 0.0, 0.0
        for member, path in members:
            if path:
                member.load_state_dict(torch.load(path, weights_only=False)["state_dict"])
            member = member.cpu()
            p = member.predict_proba(X_test).reshape(len(dm.test_idx), -1, len(epochs.class_names))
            probs = probs + p.sum(dim=1) / n_views
            ct += inference_time_s(member, X_test) * (n_views // n_members)
        pred = decoder.decide(probs).numpy()
        true, target_prob = epochs.y[dm.test_idx], probs[:, -1].numpy()
        confusion = confusion_matrix(true, pred, len(epochs.class_names))
    scores = scores_from_confusion(confusion)
    # AUC of the last class' probability (P300: "target"), for two-class decoders
    two_class = len(epochs.class_names) == 2 and len(np.unique(true)) == 2
    auc = roc_auc(true, target_prob) if two_class else float("nan")
    held_out = (int(epochs.session[dm.test_idx][0]) if protocol == "session"
                else epochs.subject if protocol == "loso" else run % split.n_folds)
    return {"subject": epochs.subject, "run": run, "seed": seed, "protocol": protocol,
            "held_out": held_out,
            "n_fit": len(dm.fit_idx), "n_val": len(dm.val_idx), "n_test": len(dm.test_idx),
            **scores.as_dict(), "ba": balanced_accuracy(confusion), "auc": auc,
            "ct_s": ct, "weight_decay": weight_decay, "checkpoint": best or "",
            "confusion": confusion}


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
    pretrain = cfg.model.get("pretrain")
    if pretrain is not None and pretrain not in PRETRAIN_METHODS:
        raise ValueError(f"model.pretrain must be one of {PRETRAIN_METHODS} or null, got "
                         f"{pretrain!r}")
    if pretrain is not None and (split.protocol == "loso" or len(subjects) < 2):
        raise ValueError("model.pretrain=other_subjects needs a within-subject protocol "
                         f"(session or kfold; got {split.protocol!r}) and at least 2 subjects "
                         f"(got {subjects})")
    units = evaluation_units([load_subject_epochs(source, s, paradigm) for s in progress_bar(
        subjects, desc="data", unit="subject")], split.protocol)
    units = [align_epochs(e, cfg.model.get("align")) for e in units]  # small_data; null: none
    plan = []  # (epochs, protocol, runs) per unit, all checked before the first fit
    for epochs in units:
        protocol = resolve_protocol(epochs, split.protocol, split.n_folds,
                                    split.on_missing_class, cfg.seed)
        runs = resolve_runs(cfg.runs, held_out_units(epochs, protocol, split.n_folds),
                            epochs.subject)
        plan.append((epochs, protocol, runs))
    rows: list[dict] = []
    bar = progress_bar(total=sum(runs for *_, runs in plan), desc=cfg.experiment_name, unit="fit")
    for index, (epochs, protocol, runs) in enumerate(plan):
        subject = epochs.subject
        pretrained = None
        if pretrain is not None:
            bar.set_postfix_str(f"sub-{subject:02d} pre-training on the others")
            pretrained = pretrain_on_others(cfg, units, index, output_dir)
        for run in range(runs):
            bar.set_postfix_str(f"sub-{subject:02d} run {run}")
            rows.append(fit_and_test(cfg, epochs, run, output_dir, protocol, pretrained))
            bar.set_postfix_str(f"sub-{subject:02d} CA {rows[-1]['ca']:.1f}%")
            bar.update()
    bar.close()
    confusion = sum(r.pop("confusion") for r in rows)
    summary = summarize_subjects(rows)
    reference = OmegaConf.to_container(cfg.reference, resolve=True) if cfg.get(
        "reference") else None
    title = f"{cfg.model.name} on {cfg.data.name}: {_plan_text(plan, len(subjects))}"
    table = subject_table_markdown(summary, title, reference)
    class_names = list(paradigm.classes)
    # Under DDP (trainer=ddp) every rank gets here with the same gathered test scores;
    # rank zero writes them.
    if getattr(rank_zero_only, "rank", 0) == 0:
        write_csv(output_dir / "metrics.csv", rows)
        write_csv(output_dir / "subjects.csv", summary)
        atomic_write_text(output_dir / "results.md", table)
        cols = class_names + ["rejected"]
        write_csv(output_dir / "confusion_matrix.csv",
                  [{"true": c, **dict(zip(cols, map(int, confusion[i]), strict=True))}
                   for i, c in enumerate(class_names)])
        plot_confusion(confusion, class_names, output_dir / "confusion_matrix.png", title,
                       show_rejected=cfg.data.reject_threshold is not None)
    return ExperimentResult(rows, summary, confusion, class_names, table)
