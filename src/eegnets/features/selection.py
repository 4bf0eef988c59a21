"""Feature selection of the thesis: minimum-redundancy maximum-relevance (mRMR, Table 4.1),
particle-swarm selection minimising Obj3 (2.4.2.3, eqs. 2.24-2.27) and stepwise linear
discriminant analysis (SWLDA, eqs. 1.13-1.14), which selects features and classifies.

All operate on feature matrices (n, M) and are fitted on training data only.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import qr
from scipy.stats import f as f_dist
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.feature_selection import SelectorMixin, mutual_info_classif, mutual_info_regression
from sklearn.utils import Tags
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, validate_data

from eegnets.features._checks import check_positive


def _check_n_features(n_features: int, n_available: int) -> None:
    if not isinstance(n_features, int | np.integer) or not 1 <= n_features <= n_available:
        raise ValueError(f"n_features must be an integer in 1..{n_available} (features), got "
                         f"{n_features!r}")


class MRMRSelector(SelectorMixin, BaseEstimator):
    """Greedy mRMR (difference form): repeatedly add the feature maximising
    ``I(f; y) - mean_{s in S} I(f; s)``, mutual informations estimated by scikit-learn's
    k-NN estimators (``mutual_info_classif`` / ``mutual_info_regression``).
    Fitted: ``ranking_`` (indices in the order chosen), ``relevance_`` (M,).

    Parameters
    ----------
    n_features : int
        Features selected.
    random_state : int or None
        Seed of the k-NN mutual-information estimators.
    """

    def __init__(self, n_features: int = 10, random_state: int | None = 0) -> None:
        self.n_features = n_features
        self.random_state = random_state

    def fit(self, X: np.ndarray, y: np.ndarray) -> MRMRSelector:
        X, y = validate_data(self, X, y)
        check_classification_targets(y)
        _check_n_features(self.n_features, X.shape[1])
        self.relevance_ = mutual_info_classif(X, y, random_state=self.random_state)
        redundancy = np.zeros(X.shape[1])
        chosen = [int(np.argmax(self.relevance_))]
        while len(chosen) < self.n_features:
            rest = np.setdiff1d(np.arange(X.shape[1]), chosen)
            redundancy[rest] += mutual_info_regression(X[:, rest], X[:, chosen[-1]],
                                                       random_state=self.random_state)
            score = self.relevance_[rest] - redundancy[rest] / len(chosen)
            chosen.append(int(rest[np.argmax(score)]))
        self.ranking_ = np.array(chosen)
        return self

    def _get_support_mask(self) -> np.ndarray:
        check_is_fitted(self, "ranking_")
        mask = np.zeros(self.n_features_in_, dtype=bool)
        mask[self.ranking_] = True
        return mask


def _pairwise_abs_sum(values: np.ndarray) -> np.ndarray:
    """Sum over ordered pairs k != l of |x_k - x_l| per column of ``values`` (n, M) -> (M,),
    in O(n log n) from the sorted values."""
    s = np.sort(values, axis=0)
    n = len(s)
    return 2.0 * ((2 * np.arange(n) - n + 1)[:, None] * s).sum(axis=0)


def obj3_terms(X: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-feature intra-class (eq. 2.24) and inter-class (eq. 2.25) distance sums -> two (M,)
    arrays; for a subset S, Obj1 = sum_S intra and Obj2 = sum_S inter. The distance between
    two data points in one feature is the absolute difference (the 1-D Euclidean norm)."""
    intra = sum(_pairwise_abs_sum(X[y == c]) for c in np.unique(y))   # eq. 2.24
    inter = _pairwise_abs_sum(X) - intra      # eq. 2.25: pairs from different classes
    return intra, inter


class PSOSelector(SelectorMixin, BaseEstimator):
    """Particle-swarm selection of ``n_features`` features minimising Obj3 (2.4.2.3).

    ``Obj3 = Obj1 / (delta + Obj2)`` (eq. 2.27) over the selected subset, with Obj1 and Obj2
    of eqs. 2.24-2.25 computed on z-scored features (so that no feature dominates the sums by
    its units). The subset size is fixed because Obj3, a ratio of sums over features, is
    always smallest for a single feature: left free, the swarm would select one.

    Binary PSO (Kennedy & Eberhart) with a fixed number of ones: a particle's position is a
    0/1 mask of ``n_features`` ones, drawn each iteration as the top ``n_features`` of
    ``velocity + Gumbel noise`` (sampling without replacement, feature i with weight
    ``exp(v_i)``). Velocities follow the constriction form with the thesis' parameters,
    ``v <- w (v + c1 r1 (p - x) + c2 r2 (g - x))``, inertia w = 0.729, self-confidence
    c1 = 2, swarm confidence c2 = 2.0 (Clerc's setting; with c1 + c2 = 4 the plain
    inertia-weight form ``w v + ...`` is outside PSO's stable region c1 + c2 < 2 (1 + w)),
    clamped to ``max_velocity``, which keeps every feature a chance of being tried.
    Fitted: ``support_`` (M,), ``objective_`` (the best Obj3), ``history_`` (best per
    iteration).

    Parameters
    ----------
    n_features : int
        Features selected (the fixed number of ones of each particle).
    n_particles, n_iterations : int
        Swarm size and iterations.
    inertia : float
        Constriction factor w.
    self_confidence, swarm_confidence : float
        c1 and c2.
    max_velocity : float
        Velocities are clamped to ``[-max_velocity, max_velocity]``.
    delta : float
        ``delta`` of Obj3 (eq. 2.27), keeps the ratio finite.
    random_state : int or None
        Seed of the swarm.
    """

    def __init__(self, n_features: int = 10, n_particles: int = 30, n_iterations: int = 100,
                 inertia: float = 0.729, self_confidence: float = 2.0,
                 swarm_confidence: float = 2.0, max_velocity: float = 4.0,
                 delta: float = 1e-6, random_state: int | None = 0) -> None:
        self.n_features = n_features
        self.n_particles = n_particles
        self.n_iterations = n_iterations
        self.inertia = inertia
        self.self_confidence = self_confidence
        self.swarm_confidence = swarm_confidence
        self.max_velocity = max_velocity
        self.delta = delta
        self.random_state = random_state

    def fit(self, X: np.ndarray, y: np.ndarray) -> PSOSelector:
        X, y = validate_data(self, X, y)
        check_classification_targets(y)
        _check_n_features(self.n_features, X.shape[1])
        check_positive("n_particles", self.n_particles, integer=True)
        check_positive("n_iterations", self.n_iterations, integer=True)
        check_positive("max_velocity", self.max_velocity)
        if len(np.unique(y)) < 2:
            raise ValueError("PSOSelector needs at least 2 classes")
        scale = X.std(axis=0)
        scale[scale == 0] = 1.0
        intra, inter = obj3_terms(X / scale, y)
        k = self.n_features
        rng = np.random.default_rng(self.random_state)

        def draw(vel: np.ndarray) -> np.ndarray:
            """(P, M) velocities -> (P, M) masks of k ones (Gumbel top-k sampling)."""
            top = np.argpartition(-(vel + rng.gumbel(size=vel.shape)), k - 1, axis=1)[:, :k]
            mask = np.zeros(vel.shape)
            np.put_along_axis(mask, top, 1.0, axis=1)
            return mask

        def objective(mask: np.ndarray) -> np.ndarray:
            return mask @ intra / (self.delta + mask @ inter)          # eq. 2.27

        vel = np.zeros((self.n_particles, X.shape[1]))
        pos = draw(vel)
        best_pos, best_val = pos.copy(), objective(pos)
        history = []
        for _ in range(self.n_iterations):
            g = best_pos[np.argmin(best_val)]
            r1, r2 = rng.random(vel.shape), rng.random(vel.shape)
            vel = self.inertia * (vel + self.self_confidence * r1 * (best_pos - pos)
                                  + self.swarm_confidence * r2 * (g - pos))
            vel = np.clip(vel, -self.max_velocity, self.max_velocity)
            pos = draw(vel)
            val = objective(pos)
            improved = val < best_val
            best_pos[improved], best_val[improved] = pos[improved], val[improved]
            history.append(best_val.min())
        self.support_ = best_pos[np.argmin(best_val)].astype(bool)
        self.objective_ = float(best_val.min())
        self.history_ = np.array(history)
        return self

    def _get_support_mask(self) -> np.ndarray:
        check_is_fitted(self, "support_")
        return self.support_


class SWLDA(ClassifierMixin, BaseEstimator):
    """Stepwise linear discriminant analysis (1.6.1.2, eqs. 1.13-1.14), binary.

    Least-squares regression of the labels coded -1/+1 on the features (eq. 1.14,
    ``w = (X^T X)^-1 X^T y``, with an intercept), grown stepwise: the candidate of smallest
    partial-F p-value enters if ``p < p_enter``; then the included feature of largest p-value
    leaves if ``p > p_remove``; until no change or ``max_features`` are in (thesis [44]:
    0.10 / 0.15, 60 features). Decision (eq. 1.13): ``w . f(x) - b > 0`` -> ``classes_[1]``.
    Fitted: ``support_`` (M,), ``coef_`` (n selected,), ``intercept_``.

    Parameters
    ----------
    p_enter : float
        Partial-F p-value below which a candidate feature enters.
    p_remove : float
        Partial-F p-value above which an included feature leaves.
    max_features : int
        Most features in the model.
    """

    def __init__(self, p_enter: float = 0.10, p_remove: float = 0.15,
                 max_features: int = 60) -> None:
        self.p_enter = p_enter
        self.p_remove = p_remove
        self.max_features = max_features

    @staticmethod
    def _fit_ls(X: np.ndarray, t: np.ndarray, cols: list[int]) -> tuple[np.ndarray, float]:
        design = np.column_stack([np.ones(len(X)), X[:, cols]])
        coef = np.linalg.lstsq(design, t, rcond=None)[0]          # eq. 1.14
        return coef, float(np.sum((t - design @ coef) ** 2))

    def _entry_pvalues(self, X: np.ndarray, t: np.ndarray, cols: list[int]) -> np.ndarray:
        """Partial-F p-value of adding each feature to ``cols`` (M,); inf for those in."""
        design = np.column_stack([np.ones(len(X)), X[:, cols]])
        q, _ = qr(design, mode="economic")
        resid = t - q @ (q.T @ t)
        x_perp = X - q @ (q.T @ X)
        norm = np.sum(x_perp ** 2, axis=0)
        gain = np.where(norm > 1e-12 * np.sum(X ** 2, axis=0),
                        (resid @ x_perp) ** 2 / np.maximum(norm, np.finfo(float).tiny), 0.0)
        dof = len(X) - design.shape[1] - 1
        f_stat = gain / np.maximum(np.sum(resid ** 2) - gain, np.finfo(float).tiny) * dof
        p = f_dist.sf(f_stat, 1, dof)
        p[cols] = np.inf
        return p

    def _removal_pvalues(self, X: np.ndarray, t: np.ndarray, cols: list[int]) -> np.ndarray:
        """Partial-F p-value of each included feature (len(cols),)."""
        design = np.column_stack([np.ones(len(X)), X[:, cols]])
        coef, rss = self._fit_ls(X, t, cols)
        dof = len(X) - design.shape[1]
        cov = np.linalg.pinv(design.T @ design) * rss / dof
        f_stat = coef[1:] ** 2 / np.maximum(np.diag(cov)[1:], np.finfo(float).tiny)
        return f_dist.sf(f_stat, 1, dof)

    def fit(self, X: np.ndarray, y: np.ndarray) -> SWLDA:
        X, y = validate_data(self, X, y)
        check_classification_targets(y)
        self.classes_ = np.unique(y)
        if len(self.classes_) != 2:
            raise ValueError("SWLDA: Only binary classification is supported; got classes "
                             f"{self.classes_.tolist()}")
        if not 0 < self.p_enter < self.p_remove <= 1:
            raise ValueError(f"need 0 < p_enter < p_remove <= 1, got p_enter={self.p_enter}, "
                             f"p_remove={self.p_remove}")
        check_positive("max_features", self.max_features, integer=True)
        t = np.where(y == self.classes_[1], 1.0, -1.0)
        cols: list[int] = []
        for _ in range(4 * X.shape[1]):       # bound: each feature enters and leaves rarely
            changed = False
            if len(cols) < min(self.max_features, len(X) - 3):
                p_in = self._entry_pvalues(X, t, cols)
                best = int(np.argmin(p_in))
                if p_in[best] < self.p_enter:
                    cols.append(best)
                    changed = True
            if cols:
                p_out = self._removal_pvalues(X, t, cols)
                worst = int(np.argmax(p_out))
                if p_out[worst] > self.p_remove:
                    cols.pop(worst)
                    changed = True
            if not changed:
                break
        self.support_ = np.zeros(X.shape[1], dtype=bool)
        self.support_[cols] = True
        coef, _ = self._fit_ls(X, t, sorted(cols))
        self.intercept_, self.coef_ = float(coef[0]), coef[1:]
        return self

    def decision_function(self, X: np.ndarray) -> np.ndarray:
        check_is_fitted(self, "coef_")
        X = validate_data(self, X, reset=False)
        return X[:, self.support_] @ self.coef_ + self.intercept_      # eq. 1.13

    def predict(self, X: np.ndarray) -> np.ndarray:
        positive = self.decision_function(X) > 0
        return self.classes_[positive.astype(int)]

    def __sklearn_tags__(self) -> Tags:
        tags = super().__sklearn_tags__()
        tags.classifier_tags.multi_class = False
        return tags
