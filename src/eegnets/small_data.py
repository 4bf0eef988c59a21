"""Options for the small-data regime of one subject of a public MI dataset (about 23 trials
per class over a few sessions), each off by default so that the plain thesis recipe
(4.3.1.1, 4.3.1.3) is unchanged:

- Euclidean alignment (``model.align: euclidean``; He & Wu 2019): each session's epochs are
  whitened by the inverse square root of that session's mean spatial covariance, so that
  every session's mean covariance is the identity. A pre-step before the projection; it
  uses no labels, only the trials of the session (the test trials of a session included,
  as in the published method; online, the reference is the calibration session's and is
  updated from the incoming unlabelled trials).
- Riemannian re-centring (``model.align: riemann``; Zanini et al. 2018): the same whitening
  by the session's affine-invariant (Riemannian) mean covariance instead of the arithmetic
  one (pyRiemann's ``mean_riemann``), which moves each session's Riemannian mean, the
  reference point of the tangent space, to the identity.
- An ensemble of seeds (``model.ensemble: K``): K decoders of one run, trained with K
  seeds on the same split, whose class probabilities are averaged before the decision.
- Sliding crops (``model.crop_s: L``, ``model.n_crops: n``): the CNN reads windows of L
  seconds; every epoch gives n evenly spaced crops, all of them training (and validation)
  examples, and a test trial's class probabilities are the mean over its n crops.
- Weight decay tuned on the inner split (``model.tune_weight_decay: [a, b, ...]``): one fit
  per value on the fold's fitting trials, the one with the lowest loss on the training
  part's validation share kept; ``model.early_stopping_patience: N`` ends a fit after N
  epochs without a lower validation loss (the best checkpoint is kept either way).
- Pre-training on the other subjects (``model.pretrain: other_subjects``,
  ``model.pretrain_epochs``): before a subject's folds, the projection and the CNN are
  fitted on every trial of the other subjects of the run (after ``model.align``, which puts
  every session of every subject in one frame, so their spatial patterns are comparable);
  each fold then fine-tunes that CNN on the subject's own fitting trials with the plain
  recipe's optimiser and epochs, keeping the pre-trained projection
  (``eegnets.training.pretrain_on_others``). No trial of the subject is seen in
  pre-training.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from pyriemann.geometry.mean import mean_riemann

from eegnets.epochs import SubjectEpochs

ALIGN_METHODS = ("euclidean", "riemann")
PRETRAIN_METHODS = ("other_subjects",)


def mean_covariance(X: np.ndarray) -> np.ndarray:
    """(n, C, T) epochs -> (C, C) mean of the trials' spatial covariances ``X_i X_iᵀ / T``
    (the band-passed epochs have zero mean, so no centring)."""
    X = np.asarray(X, dtype=np.float64)
    return np.einsum("nct,ndt->cd", X, X) / (X.shape[0] * X.shape[2])


def inverse_sqrt(C: np.ndarray) -> np.ndarray:
    """``C^-½`` of a symmetric positive-definite (C, C) matrix, by its eigendecomposition.

    Raises
    ------
    ValueError
        When ``C`` is not positive definite (e.g. a flat or duplicated channel).
    """
    w, v = np.linalg.eigh(C)
    if w.min() <= 1e-12 * max(w.max(), 0.0) or w.max() <= 0:
        raise ValueError(f"mean covariance is not positive definite (eigenvalues "
                         f"{w.min():.3g} .. {w.max():.3g}): a flat or duplicated channel?")
    return (v / np.sqrt(w)) @ v.T


def riemannian_mean_covariance(X: np.ndarray) -> np.ndarray:
    """(n, C, T) epochs -> (C, C) affine-invariant mean of the trials' spatial covariances
    ``X_i X_iᵀ / T`` (pyRiemann's fixed-point ``mean_riemann``)."""
    X = np.asarray(X, dtype=np.float64)
    return mean_riemann(np.einsum("nct,ndt->ncd", X, X) / X.shape[2])


REFERENCE_COVARIANCE = {"euclidean": mean_covariance, "riemann": riemannian_mean_covariance}


def session_alignment(X: np.ndarray, groups: np.ndarray, method: str = "euclidean"
                      ) -> np.ndarray:
    """Euclidean alignment or Riemannian re-centring: ``R_g^-½ X_i`` for each trial ``i``
    of group ``g``, with ``R_g`` the group's mean covariance (``method`` "euclidean":
    :func:`mean_covariance`, afterwards each group's mean covariance is the identity;
    "riemann": :func:`riemannian_mean_covariance`, afterwards its Riemannian mean is).

    Parameters
    ----------
    X : ndarray
        (n, C, T) epochs.
    groups : ndarray
        (n,) group (session) of each epoch.
    method : {"euclidean", "riemann"}
        The mean of the reference covariance.

    Returns
    -------
    ndarray
        (n, C, T) aligned epochs, float64 (dimensionless: whitened units).
    """
    X = np.asarray(X, dtype=np.float64)
    groups = np.asarray(groups)
    if groups.shape != (X.shape[0],):
        raise ValueError(f"groups must have shape ({X.shape[0]},), got {groups.shape}")
    reference = REFERENCE_COVARIANCE[method]
    out = np.empty_like(X)
    for g in np.unique(groups):
        idx = groups == g
        out[idx] = np.einsum("dc,nct->ndt", inverse_sqrt(reference(X[idx])), X[idx])
    return out


def align_epochs(epochs: SubjectEpochs, method: str | None) -> SubjectEpochs:
    """``epochs`` with each recording session aligned by ``method`` (``None``: unchanged).
    Pooled subjects (``trial_subject``) are aligned per (subject, session).

    Parameters
    ----------
    epochs : SubjectEpochs
        The subject's (or pooled subjects') epochs.
    method : {"euclidean", "riemann"} or None
        ``model.align`` (:func:`session_alignment`).

    Returns
    -------
    SubjectEpochs
        A copy with aligned ``X`` (same dtype as the input), or ``epochs`` itself.
    """
    if method is None:
        return epochs
    if method not in ALIGN_METHODS:
        raise ValueError(f"model.align must be one of {ALIGN_METHODS} or null, got {method!r}")
    groups = epochs.session if epochs.trial_subject is None else np.array(
        [f"{s}/{k}" for s, k in zip(epochs.trial_subject, epochs.session, strict=True)])
    X = session_alignment(epochs.X, groups, method).astype(epochs.X.dtype)
    return replace(epochs, X=X)


def crop_starts(n_times: int, crop_samples: int, n_crops: int) -> np.ndarray:
    """(n_crops,) first samples of ``n_crops`` evenly spaced windows of ``crop_samples``
    in an epoch of ``n_times`` samples, the first at 0 and the last ending at the epoch's
    end (one crop: the centred window).

    Raises
    ------
    ValueError
        When the crops do not fit the epoch or ``n_crops`` < 1.
    """
    if not 1 <= crop_samples <= n_times:
        raise ValueError(f"model.crop_s gives {crop_samples} samples per crop; it must be "
                         f"1..{n_times} (the epoch's length)")
    if n_crops < 1:
        raise ValueError(f"model.n_crops must be >= 1, got {n_crops}")
    if n_crops == 1:
        return np.array([(n_times - crop_samples) // 2])
    return np.round(np.linspace(0, n_times - crop_samples, n_crops)).astype(int)


def sliding_crops(X: np.ndarray, crop_samples: int, n_crops: int) -> np.ndarray:
    """(n, C, T) epochs -> (n, n_crops, C, crop_samples) windows at :func:`crop_starts`."""
    starts = crop_starts(X.shape[-1], crop_samples, n_crops)
    return np.stack([X[..., s:s + crop_samples] for s in starts], axis=1)
