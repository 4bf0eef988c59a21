"""Brain-actuated (P300-driven) speed controller of thesis section 2.3.1.

Two forms of the same controller:

* the time-domain law of Algorithm 1 / eq. 2.3: speed v0 e^(-lambda t), reversed at every
  P300 and set to zero after the n-th interval;
* its Pade-approximated transfer function G(s) of eq. 2.17, with the exact (non-approximated)
  Laplace transforms of eqs. 2.10 and 2.13 kept for checking the approximation.
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np


@dataclass(frozen=True)
class BrainControllerParams:
    """Parameters of eq. 2.17: n P300 events, interval T (s), P300 identification time dT (s)."""

    n: int = 3
    interval_s: float = 1.0  # T
    decay_per_s: float = 0.5  # lambda
    detect_delay_s: float = 0.0  # Delta T

    def __post_init__(self) -> None:
        if self.n < 1:
            raise ValueError(f"n must be >= 1, got {self.n}")
        if self.interval_s <= 0:
            raise ValueError(f"interval_s must be > 0, got {self.interval_s}")
        if self.decay_per_s < 0:
            raise ValueError(f"decay_per_s must be >= 0, got {self.decay_per_s}")
        if self.detect_delay_s < 0:
            raise ValueError(f"detect_delay_s must be >= 0, got {self.detect_delay_s}")

    @property
    def t1_s(self) -> float:
        """T1 = T + Delta T, the period between reversals (section 2.3.1)."""
        return self.interval_s + self.detect_delay_s


def velocity_profile(t_s: np.ndarray, v0: float, p: BrainControllerParams) -> np.ndarray:
    """Speed set-point of eq. 2.3: (-1)^k v0 e^(-lambda t) on [(k-1)T1, kT1), zero after nT1."""
    t_s = np.asarray(t_s, dtype=float)
    k = np.floor(t_s / p.t1_s).astype(int) + 1  # interval index, 1-based
    sign = np.where(k % 2 == 0, 1.0, -1.0)
    active = (t_s >= 0) & (k <= p.n)
    return np.where(active, sign * v0 * np.exp(-p.decay_per_s * t_s), 0.0)


def velocity_laplace_exact(s: complex, v0: float, p: BrainControllerParams) -> complex:
    """V(s) of eqs. 2.8-2.9 (eq. 2.10 for odd n), before the Pade step.

    The third line of eq. 2.8 (and so eq. 2.9) carries a spurious leading minus sign; summing
    the series of the first line gives v0/(s+lambda) (e^x - 1)(-z)(1 - (-z)^n)/(1 + z) with
    x = (s+lambda) T1, z = e^-x, which is what eq. 2.10 states for odd n.
    """
    z = np.exp(-(s + p.decay_per_s) * p.t1_s)
    return complex(v0 / (s + p.decay_per_s) * (1 / z - 1) * (-z) * (1 - (-z) ** p.n) / (1 + z))


def impulse_laplace_exact(s: complex, p: BrainControllerParams) -> complex:
    """X(s) of the P300 impulse train, eq. 2.12 summed as a geometric series (eq. 2.13)."""
    w = np.exp(-s * p.t1_s)
    return complex(-(1 - (-w) ** p.n) / (1 + w))


def velocity_laplace_pade(s: complex, v0: float, p: BrainControllerParams) -> complex:
    """First-order Pade form of V(s), eq. 2.11: -2 v0 / (n (s + lambda + 2/(n T1)))."""
    return -2 * v0 / (p.n * (s + p.decay_per_s + 2 / (p.n * p.t1_s)))


def laplace_numeric(t_s: np.ndarray, x: np.ndarray, s: float) -> float:
    """Numerical Laplace transform int x(t) e^(-st) dt of a sampled signal (trapezoid rule)."""
    return float(np.trapezoid(x * np.exp(-s * t_s), t_s))


def mental_tf(
    v0: float, p: BrainControllerParams, alpha_from_delay: bool = False
) -> ct.TransferFunction:
    """G(s) = 2 v0 (s + 2/(n T1)) / ((s + 2/T)(s + lambda + 2/(n T1))), eq. 2.17.

    With ``alpha_from_delay`` the factor alpha = (T + dT)/T of eq. 2.16 is kept.
    Poles: -2/T and -(lambda + 2/(n T1)); zero: -2/(n T1).
    """
    a = 2 / (p.n * p.t1_s)
    alpha = p.t1_s / p.interval_s if alpha_from_delay else 1.0
    return ct.tf(
        [2 * v0 * alpha, 2 * v0 * alpha * a],
        np.polymul([1, 2 / p.interval_s], [1, p.decay_per_s + a]),
    )
