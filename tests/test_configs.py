"""Every experiment composes and its parts instantiate."""

from __future__ import annotations

import numpy as np
import pytest
from hydra.utils import get_method, instantiate
from omegaconf import OmegaConf

from bcirun.config import compose_run_config, find_configs
from eegnets.epochs import Paradigm, load_subject_epochs
from eegnets.features.ica import ICAProjection
from eegnets.models import EEGCNN
from eegnets.montage import MI_CHANNELS, P300_CHANNELS
from eegnets.projections import IdentityProjection, OneVsRestCSP, SpatialPCA

CONFIGS = find_configs()
EXPERIMENTS = sorted(p.stem for p in (CONFIGS / "experiment").glob("*.yaml"))
# the grasp and Mask R-CNN experiments have their own tests in tests/oognet
EEG_EXPERIMENTS = [e for e in EXPERIMENTS
                   if compose_run_config([f"experiment={e}"], "/tmp").runner.startswith("eegnets.")]


def test_all_expected_experiments_exist():
    assert {"mi_csp_cnn", "p300_pca_cnn", "mi_cnn", "p300_cnn", "p300_ica_cnn"} <= set(EXPERIMENTS)


def test_default_is_mi_csp_cnn(compose_train):
    cfg = compose_train([])
    assert cfg.experiment_name == "mi_csp_cnn"
    assert cfg.data.name == "synthetic_mi" and cfg.model.name == "CSP+CNN"
    assert cfg.trainer.accelerator == "cpu" and "CSVLogger" in cfg.logger._target_


def test_every_experiment_has_a_runner():
    runners = {e: compose_run_config([f"experiment={e}"], "/tmp").runner for e in EXPERIMENTS}
    assert all(callable(get_method(r)) for r in runners.values())  # each names a function
    assert {"mi_csp_cnn", "p300_pca_cnn"} <= set(EEG_EXPERIMENTS)


@pytest.mark.parametrize("experiment", EEG_EXPERIMENTS)
def test_experiment_instantiates(experiment, compose_train, tmp_path):
    cfg = compose_train([f"experiment={experiment}"])
    job = OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"])
    resolved = OmegaConf.to_yaml(OmegaConf.to_container(job, resolve=True))
    assert "${" not in resolved and "???" not in resolved   # every value resolves
    source = instantiate(cfg.data.source)
    paradigm = Paradigm.from_config(cfg.data.paradigm)
    assert source.subjects == list(range(1, 11))
    assert set(paradigm.picks) <= set(source.channels)
    assert tuple(paradigm.picks) == {"mi": MI_CHANNELS, "p300": P300_CHANNELS}[paradigm.name]
    projection = instantiate(cfg.model.projection)
    n_components = {OneVsRestCSP: lambda p: p.n_filters * len(paradigm.classes),
                    SpatialPCA: lambda p: p.n_components,
                    IdentityProjection: lambda p: len(paradigm.picks),
                    ICAProjection: lambda p: p.n_components or len(paradigm.picks),
                    }[type(projection)](projection)
    net = EEGCNN(n_components, len(paradigm.classes), paradigm.n_times,
                 **OmegaConf.to_container(cfg.model.net))
    # every class the synthetic source generates is a scored class of the paradigm
    generated = set(source.classes) if paradigm.name == "mi" else {"target", "nontarget"}
    assert set(paradigm.classes) == generated and net.n_outputs == len(generated)
    trainer = instantiate(cfg.trainer, logger=False, enable_checkpointing=False)
    assert trainer.max_epochs == cfg.trainer.max_epochs
    assert instantiate(cfg.logger, name="x").save_dir.startswith(str(tmp_path))
    if experiment == "mi_online":  # 4 classes with rest: the thesis has no such row
        assert cfg.reference is None
    else:
        assert cfg.reference.ca > 0      # the thesis' value to stand beside ours


@pytest.mark.parametrize(("trainer", "expected"), [("gpu", {"accelerator": "gpu"}),
                                                   ("ddp", {"strategy": "ddp",
                                                            "sync_batchnorm": True})])
def test_accelerator_configs_compose(trainer, expected, compose_train):
    cfg = compose_train([f"trainer={trainer}"])
    for key, value in expected.items():
        assert cfg.trainer[key] == value


def test_wandb_logger_is_offline_without_an_account(monkeypatch, tmp_path, compose_train):
    import train

    monkeypatch.delenv("WANDB_API_KEY", raising=False)
    monkeypatch.delenv("WANDB_MODE", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))
    assert train.wandb_offline() is True
    monkeypatch.setenv("WANDB_API_KEY", "x")
    assert train.wandb_offline() is False
    cfg = compose_train(["logger=wandb"])
    assert cfg.logger.group == "mi_csp_cnn"


SYNTHETIC_DATA = sorted(p.stem for p in (CONFIGS / "data").glob("synthetic_*.yaml"))


@pytest.mark.parametrize("data", SYNTHETIC_DATA)
def test_every_synthetic_description_gives_epochs(data, compose_train):
    cfg = compose_train([f"data={data}", "data.source.n_sessions=1",
                         "data.source.trials_per_session=6"])
    paradigm = Paradigm.from_config(cfg.data.paradigm)
    epochs = load_subject_epochs(instantiate(cfg.data.source), 1, paradigm)
    assert epochs.X.shape[1:] == (len(paradigm.picks), paradigm.n_times)
    assert set(np.unique(epochs.y)) == set(range(len(paradigm.classes)))
