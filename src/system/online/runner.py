"""Set-up of online runs: decoders from ``train.py`` outputs, simulated users from the same
synthetic generators, scenes, and many trials with one log file each."""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from hydra.utils import instantiate
from omegaconf import OmegaConf

from system.grasping.perception import Perception
from system.grasping.predictors import GraspPredictor
from system.grasping.scene import CLASS_NAMES, GraspScene, generated_scene
from system.online.decoding import WindowDecoder
from system.online.direct import DirectLink
from system.online.records import EventLog, TrialRecord
from system.online.session import OnlineSettings, run_online_trial
from system.online.user import SimulatedUser, UserModel

TARGET_CLASSES = CLASS_NAMES[:8]  # the generator's named objects, in turn


def training_source(run_dir: str | os.PathLike[str]):
    """The synthetic generator a ``train.py`` run trained on (its ``config_resolved.yaml``),
    so that a simulated user's EEG comes from the decoders' own subjects."""
    path = Path(run_dir) / "config_resolved.yaml"
    if not path.is_file():
        raise FileNotFoundError(f"{path} not found: pass the output folder of a train.py run "
                                "(e.g. `python train.py experiment=mi_online`)")
    cfg = OmegaConf.load(path)
    if "_target_" not in cfg.data.source or "synthetic" not in str(cfg.data.source._target_):
        raise ValueError(f"{path}: data.source is {cfg.data.source.get('_target_')}, not a "
                         "synthetic generator; a simulated user needs one")
    return instantiate(cfg.data.source)


def checkpoint(run_dir: str | os.PathLike[str], subject: int) -> Path:
    """The subject's checkpoint of a ``train.py`` run (run 0, else the first found)."""
    folder = Path(run_dir) / "checkpoints"
    found = sorted(folder.glob(f"sub-{subject:02d}_run-*.ckpt"))
    if not found:
        raise FileNotFoundError(f"no checkpoint of subject {subject} in {folder}: train it with "
                                f"`python train.py experiment=... data.subjects=[{subject}]`")
    return found[0]


class SubjectKit:
    """One simulated subject's user and decoders (MI, P300) from two ``train.py`` runs."""

    def __init__(self, subject: int, mi_run: str | os.PathLike[str],
                 p300_run: str | os.PathLike[str], settings: OnlineSettings,
                 model: UserModel, seed: int) -> None:
        self.subject = subject
        self.mi_source, self.p300_source = training_source(mi_run), training_source(p300_run)
        ch, sf = list(self.mi_source.channels), float(self.mi_source.sfreq)
        self.mi_path, self.p300_path = checkpoint(mi_run, subject), checkpoint(p300_run, subject)
        self.ch_names, self.sfreq, self.settings = ch, sf, settings
        self.user = SimulatedUser(subject, self.mi_source, self.p300_source, model,
                                  np.random.default_rng([seed, subject, 1]))

        self._mi = WindowDecoder.from_checkpoint(self.mi_path, ch, sf, settings.mi_min_probability)
        self._p300 = WindowDecoder.from_checkpoint(self.p300_path, ch, sf, 0.0)

    def decoders(self) -> tuple[WindowDecoder, WindowDecoder]:
        """The subject's decoders, reset (no stream seen yet) for a new trial."""
        self._mi.reset()
        self._p300.reset()
        return self._mi, self._p300


def trial_scene(layouts: Sequence[str], seed: int, subject: int, trial: int) -> GraspScene:
    """Trial ``trial``'s scene for ``subject``: layouts and target classes in turn, drawn as
    :func:`~system.grasping.scene.generated_scene` draws them (every method gets the same
    scenes)."""
    return generated_scene(layouts[trial % len(layouts)],
                           TARGET_CLASSES[trial % len(TARGET_CLASSES)], seed,
                           key=(subject, trial))


def log_path(log_dir: str | os.PathLike[str], subject: int, trial: int) -> Path:
    """Where a trial's event log goes: ``log_dir/sub-XX_trial-YY.jsonl``."""
    return Path(log_dir) / f"sub-{subject:02d}_trial-{trial:02d}.jsonl"


def run_subject_trials(kit: SubjectKit, trials: int, layouts: Sequence[str],
                       perception: Perception, predictor: GraspPredictor, seed: int,
                       log_dir: str | os.PathLike[str] | None = None,
                       progress: Callable[[], None] | None = None
                       ) -> tuple[list[TrialRecord], list[dict[str, float]]]:
    """``trials`` online trials of one subject, layouts and target classes in turn; each
    trial's log is written to ``log_dir/sub-XX_trial-YY.jsonl``. Returns the records and
    the machine time per module of each trial."""
    records, machine = [], []
    for k in range(trials):
        scene = trial_scene(layouts, seed, kit.subject, k)
        try:
            mi, p300 = kit.decoders()
            link = DirectLink(kit.user, scene.target)
            record, log, times = run_online_trial(
                scene, link, mi, p300, perception, predictor, subject=kit.subject, trial=k,
                settings=kit.settings, rng=np.random.default_rng([seed, kit.subject, k, 2]),
                log=EventLog())
        finally:
            scene.close()
        if log_dir is not None:
            log.write(log_path(log_dir, kit.subject, k))
        records.append(record)
        machine.append(times)
        if progress is not None:
            progress()
    return records, machine
