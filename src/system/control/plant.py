"""DC-motor plant and inner velocity (stabilisation) loop of thesis section 2.3.2."""

from __future__ import annotations

from dataclasses import dataclass

import control as ct


@dataclass(frozen=True)
class MotorParams:
    """Armature-controlled DC motor parameters, Table 2.1 (SI units)."""

    inertia_nms2: float = 0.01  # J
    friction_nms: float = 0.1  # b
    gain_nm_per_a: float = 0.01  # K
    inductance_h: float = 0.5  # L
    # Table 2.1 lists R = 1.2 Ohm, but eq. 2.18 (0.005 s^2 + 0.06 s + 0.1001, poles -9.99 and
    # -2) only follows with R = 1 Ohm; R = 1.2 gives 0.005 s^2 + 0.062 s + 0.1201. We default
    # to the value that reproduces eqs. 2.18 and 2.20.
    resistance_ohm: float = 1.0  # R


KP = 15.0  # PD proportional gain, section 2.3.2.1
KD = 6.0  # PD derivative gain, section 2.3.2.1


def motor_tf(p: MotorParams | None = None) -> ct.TransferFunction:
    """Voltage-to-speed transfer function M(s) = K / ((Js+b)(Ls+R) + K^2), eq. 2.18."""
    p = p or MotorParams()
    s = ct.tf("s")
    return p.gain_nm_per_a / (
        (p.inertia_nms2 * s + p.friction_nms) * (p.inductance_h * s + p.resistance_ohm)
        + p.gain_nm_per_a**2
    )


def pd_tf(kp: float = KP, kd: float = KD) -> ct.TransferFunction:
    """PD velocity controller C(s) = Kp + Kd s, eq. 2.19."""
    return ct.tf([kd, kp], [1.0])


def tachometer_gain(p: MotorParams | None = None, kp: float = KP, kd: float = KD) -> float:
    """Tachometer gain Kt that makes eq. 2.20 hold.

    The closed loop M C / (1 + Kt M C) has the denominator den(M) + Kt num(MC); matching
    its s^1 coefficient with the thesis' 0.005 s^2 + 0.09 s + 0.175 gives
    Kt = (0.09 - den_1(M)) / num_1(MC). The s^0 coefficient then gives 0.4993, i.e. the
    same Kt = 0.5 up to the rounding of 0.1001 to 0.1 in eq. 2.20.
    """
    mc = motor_tf(p) * pd_tf(kp, kd)
    num = mc.num[0][0]
    den = mc.den[0][0]
    target_s1 = 0.09 / 0.005 * den[0]  # thesis denominator scaled to M's leading coefficient
    return float((target_s1 - den[1]) / num[0])


def inner_loop_tf(
    p: MotorParams | None = None, kp: float = KP, kd: float = KD, kt: float | None = None
) -> ct.TransferFunction:
    """Closed inner velocity loop G_in(s) = MC / (1 + Kt MC), eq. 2.20 (~12(s+2.5)/(s^2+18s+35))."""
    kt = tachometer_gain(p, kp, kd) if kt is None else kt
    mc = motor_tf(p) * pd_tf(kp, kd)
    return ct.minreal(ct.feedback(mc, kt), verbose=False)


def position_plant_tf(p: MotorParams | None = None) -> ct.TransferFunction:
    """Velocity reference to link angle: inner loop followed by an integrator, Fig. 2.6."""
    return inner_loop_tf(p) * ct.tf([1.0], [1.0, 0.0])
