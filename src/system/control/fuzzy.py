"""Mamdani fuzzy position controller of thesis section 3.4.1.

Error and angular displacement each have five sets (Figs. 3.3-3.4): NEAR ZERO (NZ), SMALL and
LARGE POSITIVE (SP, LP), SMALL and LARGE NEGATIVE (SN, LN). The thesis' figures give no
numbers, so the breakpoints are ours (radians): NZ spans +-0.1 rad (~ +-6 deg) and overlaps SP/SN
half-way, so that small landmark errors (0.02-0.05 rad) give small corrections; SP peaks at 0.1 rad
and LP saturates from 0.25 rad, the range of overshoots the ErrP-stopped links show. The
displacement sets use the same breakpoints except LP/LN, a triangle (0.1, 0.25, 0.4) instead of
the saturating trapezoid: with the trapezoid the centre of gravity at the 0.2 rad landmark is
0.34 rad, a loop gain > 1 that makes 0.14-0.18 rad errors oscillate between the 0.2 rad
landmarks; with the triangle the five rules (identity map, section 3.4.1) ask for a
displacement about equal to the estimated error up to 0.25 rad and saturate there.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

SET_NAMES = ("LN", "SN", "NZ", "SP", "LP")
# Rules 1-5 of section 3.4.1: error set -> displacement set.
RULES = {"SP": "SP", "SN": "SN", "NZ": "NZ", "LN": "LN", "LP": "LP"}


def trimf(x: np.ndarray, a: float, b: float, c: float) -> np.ndarray:
    """Triangular membership with feet a, c and peak b."""
    x = np.asarray(x, dtype=float)
    left = np.ones_like(x) if b == a else (x - a) / (b - a)
    right = np.ones_like(x) if c == b else (c - x) / (c - b)
    return np.clip(np.minimum(left, right), 0.0, 1.0)


def trapmf(x: np.ndarray, a: float, b: float, c: float, d: float) -> np.ndarray:
    """Trapezoidal membership with feet a, d and shoulders b, c."""
    x = np.asarray(x, dtype=float)
    left = np.ones_like(x) if b == a else (x - a) / (b - a)
    right = np.ones_like(x) if d == c else (d - x) / (d - c)
    return np.clip(np.minimum(np.minimum(left, right), 1.0), 0.0, 1.0)


def default_sets(limit_rad: float = 0.6) -> dict[str, Callable[[np.ndarray], np.ndarray]]:
    """The five error membership functions on [-limit, limit] (breakpoints: module docstring)."""
    return {
        "LN": lambda x: trapmf(x, -limit_rad, -limit_rad, -0.25, -0.1),
        "SN": lambda x: trimf(x, -0.25, -0.1, 0.0),
        "NZ": lambda x: trimf(x, -0.1, 0.0, 0.1),
        "SP": lambda x: trimf(x, 0.0, 0.1, 0.25),
        "LP": lambda x: trapmf(x, 0.1, 0.25, limit_rad, limit_rad),
    }


def default_output_sets() -> dict[str, Callable[[np.ndarray], np.ndarray]]:
    """Displacement sets: the error sets with triangular LP/LN (module docstring)."""
    return {
        **default_sets(),
        "LN": lambda x: trimf(x, -0.4, -0.25, -0.1),
        "LP": lambda x: trimf(x, 0.1, 0.25, 0.4),
    }


@dataclass
class MamdaniController:
    """Min-max inference (section 3.4.1, Steps 1-2) with centre-of-gravity defuzzification."""

    limit_rad: float = 0.6
    resolution: int = 1201
    error_sets: dict[str, Callable[[np.ndarray], np.ndarray]] = field(default_factory=dict)
    output_sets: dict[str, Callable[[np.ndarray], np.ndarray]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.limit_rad <= 0:
            raise ValueError(f"limit_rad must be > 0, got {self.limit_rad}")
        self.error_sets = self.error_sets or default_sets(self.limit_rad)
        self.output_sets = self.output_sets or default_output_sets()
        self.universe = np.linspace(-self.limit_rad, self.limit_rad, self.resolution)

    def firing_strengths(self, error_rad: float) -> dict[str, float]:
        """Membership of the (clipped) error in each antecedent set."""
        e = float(np.clip(error_rad, -self.limit_rad, self.limit_rad))
        return {name: float(mf(np.array([e]))[0]) for name, mf in self.error_sets.items()}

    def inference(self, error_rad: float) -> np.ndarray:
        """mu_B'(y) = max_i min(alpha_i, mu_Bi(y)) over the displacement universe."""
        alphas = self.firing_strengths(error_rad)
        clipped = [
            np.minimum(alphas[antecedent], self.output_sets[consequent](self.universe))
            for antecedent, consequent in RULES.items()
        ]
        return np.max(clipped, axis=0)

    def displacement_rad(self, error_rad: float) -> float:
        """Centre of gravity of the aggregated inference: the corrective angular displacement."""
        mu = self.inference(error_rad)
        area = np.trapezoid(mu, self.universe)
        if area == 0:
            return 0.0
        return float(np.trapezoid(mu * self.universe, self.universe) / area)


def landmark_offsets_rad() -> np.ndarray:
    """Landmark LED offsets from the target (section 3.4), denser near the target.

    LED flicker frequencies rise with |offset|; the nearest landmark's offset is the error the
    SSVEP decoder reports.
    """
    half = np.array([0.02, 0.05, 0.1, 0.2, 0.35, 0.5])
    return np.concatenate([-half[::-1], [0.0], half])


def sugeno_displacement_rad(controller: MamdaniController, error_rad: float) -> float:
    """Zero-order Takagi-Sugeno variant (section 5.2): weighted mean of set centres."""
    centres = {"LN": -0.35, "SN": -0.1, "NZ": 0.0, "SP": 0.1, "LP": 0.35}
    alphas = controller.firing_strengths(error_rad)
    total = sum(alphas.values())
    return 0.0 if total == 0 else sum(alphas[k] * centres[RULES[k]] for k in alphas) / total
