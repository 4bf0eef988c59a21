"""Type-2 fuzzy classifiers (the IT2FS and GT2FS rows of Table 4.1).

The thesis names these classifiers without defining them; the formulation chosen here:

* Rule per class c: "IF x_1 is A_c1 AND ... AND x_M is A_cM THEN class c".
* Footprint of uncertainty (FOU): the class's training trials are split into ``n_subsets``
  random parts; each part gives a Gaussian type-1 membership per feature (its mean and
  standard deviation). The upper membership (UMF) of A_cm is the pointwise maximum of these
  Gaussians, the lower (LMF) their minimum, and the principal membership (type-1 "centre")
  their pointwise mean. The spread between sessions' or folds' statistics is thus the
  uncertainty the type-2 set models.
* Interval type-2 (IT2): firing interval ``[prod_m LMF, prod_m UMF]`` (product t-norm,
  summed in the log domain to avoid underflow); the class score is the centre of the
  log-firing interval; the class of highest score wins.
* General type-2 (GT2), zSlice / alpha-plane representation: a triangular secondary
  membership with apex on the principal membership; the zSlice at level z is the IT2 set
  whose log-LMF and log-UMF are pulled towards the log-principal by the factor (1 - z)
  (z = 1: the principal type-1 set). Levels z_k = k / K, k = 1..K
  (``n_planes``); the score is the z-weighted average of the zSlices' IT2 scores
  (centroid type reduction over zSlices). In this formulation the GT2 score is a convex
  combination of the IT2 score and the principal (type-1) score, weighted towards the
  principal: the secondary grades make the FOU's edges count less.
"""

from __future__ import annotations

import numpy as np
from scipy.special import logsumexp
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, validate_data

from eegnets.features._checks import check_positive


class IntervalType2FuzzyClassifier(ClassifierMixin, BaseEstimator):
    """Interval type-2 fuzzy rule classifier (see the module docstring).

    Parameters
    ----------
    n_subsets : int
        Random subsets of each class's training trials; each gives one Gaussian type-1 set
        per feature, and together they span the footprint of uncertainty.
    random_state : int or None
        Seed of the subset split.

    Attributes
    ----------
    classes_ : ndarray
        The training classes.
    means_, stds_ : ndarray
        (n_classes, n_subsets, M) centres and widths of the Gaussian type-1 sets.
    """

    def __init__(self, n_subsets: int = 5, random_state: int | None = 0) -> None:
        self.n_subsets = n_subsets
        self.random_state = random_state

    def _z_levels(self) -> np.ndarray:
        """zSlice levels: IT2 is the single slice z = 0 (the whole FOU)."""
        return np.zeros(1)

    def fit(self, X: np.ndarray, y: np.ndarray) -> IntervalType2FuzzyClassifier:
        X, y = validate_data(self, X, y)
        check_classification_targets(y)
        check_positive("n_subsets", self.n_subsets, integer=True)
        self.classes_ = np.unique(y)
        self._z_levels()                       # validates subclass parameters
        rng = np.random.default_rng(self.random_state)
        floor = 1e-3 * X.std(axis=0) + np.finfo(float).tiny
        means, stds = [], []
        for c in self.classes_:
            Xc = X[y == c]
            if len(Xc) < 2 * self.n_subsets:
                raise ValueError(f"class {c!r} has {len(Xc)} trials; n_subsets="
                                 f"{self.n_subsets} needs at least {2 * self.n_subsets}")
            parts = np.array_split(rng.permutation(len(Xc)), self.n_subsets)
            means.append([Xc[p].mean(axis=0) for p in parts])
            stds.append([np.maximum(Xc[p].std(axis=0, ddof=1), floor) for p in parts])
        self.means_, self.stds_ = np.array(means), np.array(stds)
        return self

    def log_memberships(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Log lower, principal and upper memberships of each feature in each class's
        antecedent set -> three (n, n_classes, M) arrays, lower <= principal <= upper."""
        check_is_fitted(self, "means_")
        X = validate_data(self, X, reset=False)
        z = (X[:, None, None, :] - self.means_[None]) / self.stds_[None]
        log_mu = -0.5 * z ** 2                                    # (n, K, S, M) Gaussians
        principal = logsumexp(log_mu, axis=2) - np.log(log_mu.shape[2])
        return log_mu.min(axis=2), principal, log_mu.max(axis=2)

    def class_scores(self, X: np.ndarray) -> np.ndarray:
        """Class scores (n, n_classes): type-reduced log firing strength of each rule."""
        lower, principal, upper = self.log_memberships(X)
        levels = self._z_levels()
        weights = np.where(levels > 0, levels, 1.0)
        scores = 0.0
        for z, w in zip(levels, weights, strict=True):
            lo = principal - (1 - z) * (principal - lower)
            hi = principal + (1 - z) * (upper - principal)
            # product t-norm over features, then the centre of the firing interval
            scores = scores + w * 0.5 * (lo.sum(axis=2) + hi.sum(axis=2))
        return scores / weights.sum()

    def decision_function(self, X: np.ndarray) -> np.ndarray:
        """:meth:`class_scores`; for two classes, as scikit-learn expects, the (n,) margin
        of ``classes_[1]`` over ``classes_[0]``."""
        scores = self.class_scores(X)
        return scores[:, 1] - scores[:, 0] if len(self.classes_) == 2 else scores

    def predict(self, X: np.ndarray) -> np.ndarray:
        scores = self.class_scores(X)
        return self.classes_[np.argmax(scores, axis=1)]


class GeneralType2FuzzyClassifier(IntervalType2FuzzyClassifier):
    """General type-2 fuzzy rule classifier with ``n_planes`` zSlices (module docstring).

    Parameters
    ----------
    n_subsets : int
        As in :class:`IntervalType2FuzzyClassifier`.
    n_planes : int
        zSlices of the secondary membership, at levels ``k / n_planes``, k = 1..n_planes.
    random_state : int or None
        Seed of the subset split.
    """

    def __init__(self, n_subsets: int = 5, n_planes: int = 4,
                 random_state: int | None = 0) -> None:
        super().__init__(n_subsets=n_subsets, random_state=random_state)
        self.n_planes = n_planes

    def _z_levels(self) -> np.ndarray:
        check_positive("n_planes", self.n_planes, integer=True)
        return np.arange(1, self.n_planes + 1) / self.n_planes
