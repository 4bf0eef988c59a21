"""Stochastic models of the EEG decoders used in the closed loop.

A decoder detects a brain event with probability ``tpr`` after the event's physiological
latency plus the decoder's computation time, and raises false alarms at a rate derived from
``fpr`` per decision window. Defaults are the subject averages of Table 2.5 (SSVEP, MI, P300),
the P300 latencies of Table 2.6 and the AAR+LSVM ErrP classifier of Table 3.1.

Class decisions (SSVEP link selection, Table 2.2; MI direction, Table 2.3) can also be wrong:
per decision window the decoder outputs the attended class with probability ``tpr``, one of the
other ``k - 1`` classes with probability min((k - 1) fpr, 1 - tpr) (each wrong class is a false
positive of that class), and nothing otherwise. With Table 2.5 this gives 0.08 = 1 - 0.92 for
the 3-link SSVEP selection and 0.04 for the 2-class MI direction.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

WINDOW_S = 1.0  # moving decision window of the testing session, section 2.5.3
P300_LATENCIES_S = np.array([0.364, 0.356, 0.362, 0.356, 0.371, 0.395])  # Table 2.6


@dataclass(frozen=True)
class DecoderModel:
    """Detection probability, false-positive rate per window, latency and compute time."""

    name: str
    tpr: float
    fpr: float
    latency_mean_s: float = 0.0  # physiological latency of the brain response
    latency_sd_s: float = 0.0
    compute_s: float = 0.0  # CT of Table 2.5
    window_s: float = WINDOW_S

    def __post_init__(self) -> None:
        for field, value in (("tpr", self.tpr), ("fpr", self.fpr)):
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{self.name}: {field} must be in [0, 1], got {value}")
        for field, value in (
            ("latency_mean_s", self.latency_mean_s),
            ("latency_sd_s", self.latency_sd_s),
            ("compute_s", self.compute_s),
        ):
            if value < 0:
                raise ValueError(f"{self.name}: {field} must be >= 0, got {value}")
        if self.window_s <= 0:
            raise ValueError(f"{self.name}: window_s must be > 0, got {self.window_s}")

    def detection_delay_s(self, rng: np.random.Generator) -> float:
        """Time from the brain event to the decoder's output (latency + compute time)."""
        latency = (
            rng.normal(self.latency_mean_s, self.latency_sd_s)
            if self.latency_sd_s
            else (self.latency_mean_s)
        )
        return max(latency, 0.0) + self.compute_s

    def detects(self, rng: np.random.Generator) -> bool:
        """One attempt: True with probability tpr."""
        return bool(rng.random() < self.tpr)

    def false_alarm(self, rng: np.random.Generator, dt_s: float) -> bool:
        """False detection within ``dt_s`` for a Poisson process with P(>=1 per window) = fpr."""
        rate_per_s = -np.log1p(-min(self.fpr, 1 - 1e-12)) / self.window_s
        return bool(rng.random() < rate_per_s * dt_s)

    def wrong_class_prob(self, n_classes: int) -> float:
        """P(a wrong class) per decision window: min((k - 1) fpr, 1 - tpr), k = ``n_classes``."""
        if n_classes < 2:
            raise ValueError(f"{self.name}: n_classes must be >= 2, got {n_classes}")
        return min((n_classes - 1) * self.fpr, 1.0 - self.tpr)

    def decide(self, rng: np.random.Generator, n_classes: int) -> tuple[float, bool]:
        """(time to the first class decision, whether it is the attended class).

        Windows of (window + CT) repeat until the decoder commits; the time is inf if it never
        does (tpr = 0 and fpr = 0).
        """
        wrong = self.wrong_class_prob(n_classes)
        p_decide = self.tpr + wrong
        if p_decide <= 0:
            return float("inf"), False
        windows = int(rng.geometric(min(p_decide, 1.0)))
        correct = bool(rng.random() * p_decide < self.tpr)
        return windows * (self.window_s + self.compute_s), correct

    def with_rates(self, tpr: float, fpr: float, compute_s: float | None = None) -> DecoderModel:
        """Copy with measured rates (and optionally compute time)."""
        return replace(
            self, tpr=tpr, fpr=fpr, compute_s=self.compute_s if compute_s is None else compute_s
        )


def ssvep_default() -> DecoderModel:
    """SSVEP decoder, Table 2.5 averages (TPR 0.92, FPR 0.04, CT 0.091 s)."""
    return DecoderModel("ssvep", tpr=0.92, fpr=0.04, compute_s=0.091)


def mi_default() -> DecoderModel:
    """MI decoder, Table 2.5 averages (TPR 0.93, FPR 0.04, CT 0.422 s)."""
    return DecoderModel("mi", tpr=0.93, fpr=0.04, compute_s=0.422)


def p300_default() -> DecoderModel:
    """P300 decoder, Table 2.5 (TPR 0.90, FPR 0.03, CT 0.108 s) with Table 2.6 latency."""
    return DecoderModel(
        "p300",
        tpr=0.90,
        fpr=0.03,
        latency_mean_s=float(P300_LATENCIES_S.mean()),
        latency_sd_s=float(P300_LATENCIES_S.std(ddof=1)),
        compute_s=0.108,
        window_s=WINDOW_S,
    )


def errp_default() -> DecoderModel:
    """ErrP decoder, Table 3.1 AAR+LSVM (TPR 0.91, FPR 0.04), 250 ms windows (3.5.4).

    The thesis gives no ErrP latency or compute time; 0.30 +- 0.03 s latency and the P300
    decoder's 0.108 s compute time are our assumptions.
    """
    return DecoderModel(
        "errp",
        tpr=0.91,
        fpr=0.04,
        latency_mean_s=0.30,
        latency_sd_s=0.03,
        compute_s=0.108,
        window_s=0.25,
    )


def load_measured(path: str | Path, base: DecoderModel) -> DecoderModel:
    """``base`` with tpr/fpr (and ct_s if present) averaged from a decoder metrics CSV.

    The CSV is the ``metrics.csv`` written by ``python train.py`` (columns subject, run, ...,
    ca, tpr, fpr, kappa, ct_s); only tpr and fpr are required.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"decoder metrics file not found: {path}")
    with path.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        raise ValueError(f"decoder metrics file {path} has no rows")
    missing = {"tpr", "fpr"} - set(rows[0])
    if missing:
        raise ValueError(f"decoder metrics file {path} lacks columns {sorted(missing)}")
    tpr = float(np.mean([float(r["tpr"]) for r in rows]))
    fpr = float(np.mean([float(r["fpr"]) for r in rows]))
    ct_s = float(np.mean([float(r["ct_s"]) for r in rows])) if "ct_s" in rows[0] else None
    return base.with_rates(tpr, fpr, ct_s)
