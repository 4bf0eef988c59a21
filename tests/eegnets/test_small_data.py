"""The small-data regime: the synthetic description of one EEGMMIDB-like subject, session
drift, the tangent-space and CSP + LDA reference rows (plain and session-aligned) with the
window options of the benchmark, and the CSP + CNN options of ``eegnets.small_data``
(Euclidean alignment, Riemannian re-centring, an ensemble of seeds, sliding crops), with the
defaults left at the plain thesis recipe."""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np
import pytest
import torch
from hydra.utils import instantiate

from bcirun.config import compose_run_config
from eegnets.datamodule import EEGDataModule
from eegnets.epochs import Paradigm, SubjectEpochs, load_subject_epochs
from eegnets.projections import OneVsRestCSP
from eegnets.reference import riemann
from eegnets.small_data import (
    align_epochs,
    crop_starts,
    mean_covariance,
    riemannian_mean_covariance,
    session_alignment,
    sliding_crops,
)
from eegnets.synthetic import SyntheticMotorImagery
from eegnets.thesis_tables.mi_references import (
    BEST,
    CSP_LDA,
    mi_references,
    parse_variants,
    window_overrides,
)
from eegnets.training import _fit_member, fit_and_test, pretrain_on_others, run_experiment

TINY_SOURCE = {"n_subjects": 1, "n_sessions": 2, "trials_per_session": 6}
# mean |x| (V) of session 1 of TINY_SOURCE: the generator's own draws (session_drift=0
# draws nothing more)
_PINNED_ABS_MEAN = 1.0830823912411938e-05


def test_small_description_has_the_stated_trials_sessions_and_drift(tmp_path):
    """3 sessions x 23 trials: 8 left, 8 right, 7 feet per session, 24 / 24 / 21 in all."""
    cfg = compose_run_config(["data=synthetic_mi_small"], tmp_path)
    assert cfg.data.split.protocol == "kfold" and cfg.data.source.session_drift > 0
    source = instantiate(cfg.data.source)
    assert source.background.blink_rate_hz > 0.15                  # more blinks than default
    epochs = load_subject_epochs(source, 1, Paradigm.from_config(cfg.data.paradigm))
    assert np.bincount(epochs.y).tolist() == [24, 24, 21]
    assert sorted(set(epochs.session.tolist())) == [1, 2, 3]
    for s in (1, 2, 3):
        assert np.bincount(epochs.y[epochs.session == s]).tolist() == [8, 8, 7]


def test_defaults_are_the_plain_thesis_recipe(tmp_path):
    cfg = compose_run_config([], tmp_path)
    assert cfg.model.align is None and cfg.model.ensemble == 1 and cfg.model.crop_s is None
    assert cfg.data.source.get("session_drift") is None      # synthetic_mi: no drift
    assert SyntheticMotorImagery().session_drift == 0.0


def test_zero_drift_keeps_the_recordings_and_drift_changes_only_the_sessions():
    plain = SyntheticMotorImagery(**TINY_SOURCE).load(1)
    zero = SyntheticMotorImagery(**TINY_SOURCE, session_drift=0.0).load(1)
    drift = SyntheticMotorImagery(**TINY_SOURCE, session_drift=0.3).load(1)
    for p, z, d in zip(plain, zero, drift, strict=True):
        assert np.array_equal(p.get_data(), z.get_data())              # bit-identical
        assert list(p.annotations.onset) == list(d.annotations.onset)  # same schedule
        assert not np.allclose(p.get_data(), d.get_data())
    # the old recordings, pinned by their overall scale
    data = plain[0].get_data()
    assert data.shape == (len(plain[0].ch_names), plain[0].n_times)
    assert np.isclose(np.abs(data).mean(), _PINNED_ABS_MEAN, rtol=1e-6)
    # each session draws its own channel gains: the per-channel power ratio of the drifting
    # to the plain recording differs between the two sessions
    ratio = [d.get_data().std(axis=1) / p.get_data().std(axis=1)
             for p, d in zip(plain, drift, strict=True)]
    assert np.abs(np.log(ratio[0]) - np.log(ratio[1])).max() > 0.1


def test_drift_perturbs_depth_and_patterns_per_session():
    source = SyntheticMotorImagery(**TINY_SOURCE, session_drift=0.3)
    profile = {"depth": 0.6, "patterns": {"C3": np.ones(4)}}
    a = source._drift_profile(profile, np.random.default_rng(1))
    b = source._drift_profile(profile, np.random.default_rng(2))
    assert a["depth"] != b["depth"] and 0 <= a["depth"] <= 0.95
    assert not np.allclose(a["patterns"]["C3"], b["patterns"]["C3"])
    assert profile["depth"] == 0.6                                      # input untouched
    with pytest.raises(ValueError, match="session_drift"):
        SyntheticMotorImagery(session_drift=-0.1)


def _epochs(n: int = 30, n_chans: int = 4, n_times: int = 50, seed: int = 0) -> SubjectEpochs:
    rng = np.random.default_rng(seed)
    mixing = [rng.normal(size=(n_chans, n_chans)) for _ in range(3)]
    session = np.repeat([1, 2, 3], n // 3)
    X = np.stack([mixing[s - 1] @ rng.normal(size=(n_chans, n_times)) for s in session])
    return SubjectEpochs(X=X, y=np.arange(n) % 3, session=session,
                         ch_names=[f"c{i}" for i in range(n_chans)],
                         class_names=["a", "b", "c"], sfreq=100.0, subject=1)


def test_euclidean_alignment_makes_each_session_mean_covariance_the_identity():
    e = _epochs()
    assert not np.allclose(mean_covariance(e.X[e.session == 1]), np.eye(4), atol=0.1)
    aligned = align_epochs(e, "euclidean")
    for s in (1, 2, 3):
        assert np.allclose(mean_covariance(aligned.X[aligned.session == s]), np.eye(4),
                           atol=1e-8)
    assert np.array_equal(aligned.y, e.y) and aligned.X.shape == e.X.shape
    assert align_epochs(e, None) is e
    with pytest.raises(ValueError, match="model.align"):
        align_epochs(e, "log-euclidean")
    # pooled subjects are aligned per (subject, session), not per session id
    pooled = replace(e, trial_subject=np.tile([1, 2], 15))
    out = align_epochs(pooled, "euclidean")
    idx = (pooled.trial_subject == 2) & (pooled.session == 1)
    assert np.allclose(mean_covariance(out.X[idx]), np.eye(4), atol=1e-8)


def test_euclidean_alignment_names_a_rank_deficient_session():
    X = np.zeros((4, 3, 20))
    X[:, :2] = np.random.default_rng(0).normal(size=(4, 2, 20))     # channel 3 flat
    with pytest.raises(ValueError, match="positive definite"):
        session_alignment(X, np.ones(4))


def test_riemannian_recentring_moves_each_session_riemannian_mean_to_the_identity():
    e = _epochs()
    aligned = align_epochs(e, "riemann")
    for s in (1, 2, 3):
        X = aligned.X[aligned.session == s]
        assert np.allclose(riemannian_mean_covariance(X), np.eye(4), atol=1e-6)
        # the arithmetic mean is not the identity (it is for Euclidean alignment)
        assert not np.allclose(mean_covariance(X), np.eye(4), atol=1e-3)
    # two trials with diagonal covariances diag(1, 4) and diag(4, 1): their Riemannian mean
    # is the geometric mean diag(2, 2), the arithmetic mean diag(2.5, 2.5)
    T = 400
    q, _ = np.linalg.qr(np.random.default_rng(1).normal(size=(T, 2)))
    z = np.sqrt(T) * q.T                                  # z zᵀ / T = I exactly
    X = np.stack([np.diag([1.0, 2.0]) @ z, np.diag([2.0, 1.0]) @ z])
    assert np.allclose(riemannian_mean_covariance(X), np.diag([2.0, 2.0]), atol=1e-6)
    assert np.allclose(mean_covariance(X), np.diag([2.5, 2.5]), atol=1e-6)


def test_tangent_space_pipeline_decodes_separable_mi(mi_paradigm):
    source = SyntheticMotorImagery(n_subjects=1, n_sessions=2, trials_per_session=30,
                                   snr=2.0, erd_depth=0.9)
    e = load_subject_epochs(source, 1, mi_paradigm)
    train = e.session == 1
    clf = riemann("MI")(e).fit(e.X[train], e.y[train])
    assert (clf.predict(e.X[~train]) == e.y[~train]).mean() > 0.6       # chance is 1/3


def test_window_and_variant_options():
    assert window_overrides(None, None) == []
    assert window_overrides(0.5, 2.5) == ["data.paradigm.tmin_s=0.5",
                                          "data.paradigm.tmax_s=2.5"]
    assert parse_variants(["EA=model.align=euclidean,model.ensemble=3"]) == {
        "CSP + CNN, EA": ["model.align=euclidean", "model.ensemble=3"]}
    assert parse_variants(["wd=model.tune_weight_decay=[0.01,0.1],runs=5"]) == {
        "CSP + CNN, wd": ["model.tune_weight_decay=[0.01,0.1]", "runs=5"]}
    with pytest.raises(ValueError, match="--variant"):
        parse_variants(["EA"])


@pytest.mark.slow
def test_tiny_benchmark_has_csp_lda_the_window_and_a_variant(tmp_path):
    """1 subject of the small description, 1 fold, 1 epoch, window 0.5-2.5 s: CSP + LDA and
    the tangent-space row run on the same folds, plain and Euclidean-aligned, the
    differences name the best reference, and an EA + ensemble variant is compared with the
    plain recipe."""
    args = argparse.Namespace(
        data="synthetic_mi_small", root=None, experiment="mi_csp_cnn", subjects=[1], runs=1,
        seed=0, protocol="kfold", tmin=0.5, tmax=2.5, out=tmp_path,
        variant=["EA=model.align=euclidean,model.ensemble=2"], align_references=["euclidean"],
        override=["trainer.max_epochs=1", "data.source.n_subjects=1"])
    out = mi_references(args)
    names = {r["classifier"] for r in out.tables["rows.csv"]}
    assert {"CSP + CNN", "CSP + CNN, EA", CSP_LDA.name} <= names
    assert {"Riemann (pyRiemann, reference)", "CSP + LDA + EA (reference)",
            "Riemann + EA (pyRiemann, reference)"} <= names
    diffs = out.tables["differences.csv"]
    best = [d for d in diffs if d["reference"] == BEST and d["ours"] == "CSP + CNN"]
    assert len(best) == 1 and best[0]["best"] in names
    assert out.tables["variants.csv"][0]["variant"] == "CSP + CNN, EA"
    assert "window 0.5-2.5 s" in out.printed and "diff best reference:" in out.printed
    cfg = compose_run_config(["experiment=mi_csp_cnn", "data=synthetic_mi_small",
                              *window_overrides(0.5, 2.5)], tmp_path / "cfg")
    assert (cfg.data.paradigm.tmin_s, cfg.data.paradigm.tmax_s) == (0.5, 2.5)


@pytest.mark.slow
def test_ensemble_with_crops_trains_k_members_and_keeps_member_zero_name(tmp_path):
    cfg = compose_run_config(["data=synthetic_mi_small", "data.source.n_subjects=1",
                              "runs=1", "trainer.max_epochs=2", "model.ensemble=2",
                              "data.paradigm.tmax_s=2.5", "model.crop_s=1.5"], tmp_path)
    result = run_experiment(cfg, tmp_path)
    row = result.rows[0]
    assert row["n_test"] == 14 and 0 <= row["ca"] <= 100 and row["ct_s"] > 0
    names = sorted(p.name for p in (tmp_path / "checkpoints").glob("*.ckpt"))
    assert names == ["sub-01_run-0.ckpt", "sub-01_run-0_member-1.ckpt"]
    logs = sorted(p.name for p in (tmp_path / "logs" / "sub-01").iterdir())
    assert logs == ["run-0", "run-0_member-1"]


def test_sliding_crops_have_the_stated_number_length_and_positions():
    X = np.arange(2 * 1 * 10, dtype=float).reshape(2, 1, 10)
    assert crop_starts(10, 6, 3).tolist() == [0, 2, 4]              # first at 0, last at end
    assert crop_starts(10, 6, 1).tolist() == [2]                    # one crop: centred
    crops = sliding_crops(X, 6, 3)
    assert crops.shape == (2, 3, 1, 6)
    assert np.array_equal(crops[1, 2, 0], X[1, 0, 4:10])
    with pytest.raises(ValueError, match="model.crop_s"):
        crop_starts(10, 11, 2)
    with pytest.raises(ValueError, match="model.n_crops"):
        crop_starts(10, 5, 0)


def test_datamodule_serves_crops_with_their_epochs_labels():
    e = _epochs(n=30, n_times=50)
    dm = EEGDataModule(e, OneVsRestCSP(n_filters=1), protocol="kfold", run=0,
                       crop_samples=30, n_crops=4)
    dm.setup()
    assert dm.n_times == 30
    X, y = next(iter(dm.test_dataloader()))
    n_test = len(dm.test_idx)
    assert len(dm.test_dataloader().dataset) == 4 * n_test and X.shape[1:] == (4, 30)
    assert np.array_equal(dm.examples(dm.test_idx)[1], np.repeat(e.y[dm.test_idx], 4))
    plain = EEGDataModule(e, OneVsRestCSP(n_filters=1), protocol="kfold", run=0)
    plain.setup()
    assert plain.n_times == 50 and len(plain.test_dataloader().dataset) == n_test


def _pretrain_config(tmp_path, *overrides):
    return compose_run_config(["data=synthetic_mi_small", "data.source.n_subjects=2",
                               "data.subjects=[1,2]", "trainer.max_epochs=1",
                               "model.pretrain=other_subjects", "model.pretrain_epochs=1",
                               *overrides], tmp_path)


def test_pretraining_sees_only_the_other_subjects_and_fine_tuning_starts_from_it(tmp_path):
    cfg = _pretrain_config(tmp_path)
    source, paradigm = instantiate(cfg.data.source), Paradigm.from_config(cfg.data.paradigm)
    units = [load_subject_epochs(source, s, paradigm) for s in (1, 2)]
    # subject 1's trials are NaN: any of them in the projection or the CNN would show
    units[0] = replace(units[0], X=np.full_like(units[0].X, np.nan))
    pre = pretrain_on_others(cfg, units, 0, tmp_path)
    n_other = len(units[1])
    assert pre.n_trials == n_other - int(np.ceil(0.2 * n_other))   # its validation share out
    assert np.isfinite(pre.projection.filters_).all()
    assert all(torch.isfinite(v).all() for v in pre.state_dict.values())
    assert (tmp_path / "checkpoints" / "sub-01_pretrain.ckpt").exists()
    # zero fine-tuning epochs: the subject's decoder is the pre-trained one, with its
    # projection, and its own class weights
    decoder, dm, _, _ = _fit_member(cfg, units[1], 0, tmp_path, "kfold", 0,
                                    pretrained=pre, max_epochs=0)
    assert not dm.fit_projection and np.array_equal(dm.projection.filters_,
                                                    pre.projection.filters_)
    for k, v in decoder.state_dict().items():
        if k != "class_weights":
            assert torch.equal(v, pre.state_dict[k]), k
    own = torch.tensor(dm.class_weights()) if cfg.data.balance_classes else torch.ones(3)
    assert torch.allclose(decoder.class_weights, own.float())


def test_pretraining_is_refused_across_subjects_and_for_unknown_methods(tmp_path):
    for override, message in [("data.split.protocol=loso", "within-subject protocol"),
                              ("data.subjects=[1]", "at least 2 subjects"),
                              ("model.pretrain=everyone", "model.pretrain must be one of")]:
        with pytest.raises(ValueError, match=message):
            run_experiment(_pretrain_config(tmp_path, override), tmp_path)
    assert not (tmp_path / "checkpoints").exists()             # refused before any fit


def _best_val_loss(path):
    state = torch.load(path, weights_only=False)["callbacks"]
    return float(next(v["best_model_score"] for k, v in state.items()
                      if k.startswith("ModelCheckpoint")))


def test_weight_decay_tuned_on_the_validation_share_and_early_stopping(tmp_path):
    cfg = compose_run_config(["data=synthetic_mi_small", "data.source.n_subjects=1",
                              "trainer.max_epochs=3", "model.tune_weight_decay=[0.0,0.5]"],
                             tmp_path)
    source, paradigm = instantiate(cfg.data.source), Paradigm.from_config(cfg.data.paradigm)
    e = load_subject_epochs(source, 1, paradigm)
    row = fit_and_test(cfg, e, 0, tmp_path, "kfold")
    losses = {wd: _best_val_loss(tmp_path / "checkpoints" / f"sub-01_run-0_wd-{wd:g}.ckpt")
              for wd in (0.0, 0.5)}
    assert row["weight_decay"] == min(losses, key=losses.get)
    assert row["checkpoint"].endswith(f"wd-{row['weight_decay']:g}.ckpt")
    # patience 0: the fit ends at the first epoch without a lower validation loss
    cfg = compose_run_config(["data=synthetic_mi_small", "data.source.n_subjects=1",
                              "trainer.max_epochs=60", "model.early_stopping_patience=0"],
                             tmp_path / "stop")
    *_, trainer, _ = _fit_member(cfg, e, 0, tmp_path / "stop", "kfold", 0)
    assert trainer.current_epoch < 59 and trainer.should_stop
