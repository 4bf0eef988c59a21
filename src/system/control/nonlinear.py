"""Non-linear speed laws of thesis section 5.2 and their describing-function analysis.

Law 1 (eqs. 5.1-5.3): relay with dead zone, speed K sign(e) for |e| >= delta, else 0.
Law 2 (eqs. 5.4-5.6): eq. 5.4 as printed ("alpha e for |e| >= delta") contradicts 5.5-5.6;
we read it as the linear band alpha e for |e| < delta with +-K outside (a saturation).

The user perceives the error with a delay (P300 latency + decoding), so the loop is
law -> G_in(s) e^(-s tau) / s; the describing function of each law against that plant says
when a limit cycle appears.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import control as ct
import numpy as np
from scipy import optimize

from system.control.plant import inner_loop_tf
from system.control.simulation import LinkDynamics

SpeedLaw = Callable[[float], float]


def relay_deadzone_law(gain_rad_s: float, deadzone_rad: float) -> SpeedLaw:
    """Eqs. 5.1-5.3."""
    if gain_rad_s <= 0 or deadzone_rad < 0:
        raise ValueError(
            f"need gain_rad_s > 0 and deadzone_rad >= 0, got {gain_rad_s}, {deadzone_rad}"
        )
    return lambda e: float(gain_rad_s * np.sign(e)) if abs(e) >= deadzone_rad else 0.0


def saturation_law(slope_per_s: float, gain_rad_s: float, deadzone_rad: float) -> SpeedLaw:
    """Eqs. 5.4-5.6 read as alpha e inside |e| < delta and +-K outside."""
    if slope_per_s <= 0 or gain_rad_s <= 0 or deadzone_rad <= 0:
        raise ValueError(
            f"need slope_per_s, gain_rad_s, deadzone_rad > 0, got {slope_per_s}, {gain_rad_s}, "
            f"{deadzone_rad}"
        )
    return lambda e: slope_per_s * e if abs(e) < deadzone_rad else float(gain_rad_s * np.sign(e))


@dataclass
class PhaseTrace:
    t_s: np.ndarray
    error_rad: np.ndarray
    error_rate_rad_s: np.ndarray


def simulate_law(
    law: SpeedLaw, target_rad: float, delay_s: float, duration_s: float = 30.0, dt_s: float = 0.01
) -> PhaseTrace:
    """Closed loop: delayed error -> speed law -> inner loop + integrator (Figs. 5.2, 5.4)."""
    if delay_s < 0:
        raise ValueError(f"delay_s must be >= 0, got {delay_s}")
    link = LinkDynamics(dt_s)
    n = int(round(duration_s / dt_s))
    lag = int(round(delay_s / dt_s))
    err = np.zeros(n)
    rate = np.zeros(n)
    for i in range(n):
        err[i] = target_rad - link.position_rad
        seen = err[i - lag] if i >= lag else err[0]
        link.step(law(seen))
        rate[i] = -link.velocity_rad_s
    return PhaseTrace(np.arange(n) * dt_s, err, rate)


def loop_plant(delay_s: float, pade_order: int = 6) -> ct.TransferFunction:
    """G_in(s) e^(-s tau) / s with a Pade delay."""
    delay = ct.tf(*ct.pade(delay_s, pade_order)) if delay_s > 0 else ct.tf([1], [1])
    return inner_loop_tf() * delay * ct.tf([1], [1, 0])


def relay_deadzone_df(amplitude_rad: np.ndarray, gain_rad_s: float, deadzone_rad: float):
    """N(A) = 4K/(pi A) sqrt(1 - (delta/A)^2) for A >= delta, else 0."""
    a = np.asarray(amplitude_rad, dtype=float)
    ratio = np.clip(deadzone_rad / np.maximum(a, 1e-12), 0, 1)
    return np.where(a >= deadzone_rad, 4 * gain_rad_s / (np.pi * a) * np.sqrt(1 - ratio**2), 0.0)


def phase_crossover(delay_s: float) -> tuple[float, float]:
    """(omega_pc, |P(j omega_pc)|) where the loop plant's phase is -180 deg."""
    gm, _, _, w_pc, _, _ = ct.stability_margins(loop_plant(delay_s))
    return float(w_pc), float(1 / gm)


@dataclass(frozen=True)
class LimitCycle:
    oscillates: bool
    frequency_rad_s: float
    amplitude_rad: float  # stable (larger) DF solution; nan if none


def relay_limit_cycle(gain_rad_s: float, deadzone_rad: float, delay_s: float) -> LimitCycle:
    """Describing-function prediction for law 1: oscillation iff max N(A) |P| >= 1.

    max N = 2K/(pi delta) at A = delta sqrt(2); the larger root of N(A)|P| = 1 is the stable
    limit cycle.
    """
    w, mag = phase_crossover(delay_s)
    if not np.isfinite(w):
        return LimitCycle(False, float("nan"), float("nan"))
    peak_a = deadzone_rad * np.sqrt(2) if deadzone_rad > 0 else 1e-9
    if relay_deadzone_df(peak_a, gain_rad_s, deadzone_rad) * mag < 1:
        return LimitCycle(False, w, float("nan"))
    a = optimize.brentq(
        lambda x: relay_deadzone_df(x, gain_rad_s, deadzone_rad) * mag - 1, peak_a, 1e3
    )
    return LimitCycle(True, w, float(a))


def saturation_slope_limit(delay_s: float) -> float:
    """Law 2 oscillates iff alpha exceeds the gain margin of G_in e^(-s tau)/s."""
    return float(1 / phase_crossover(delay_s)[1])
