"""The IRB 120 as a standard Denavit-Hartenberg chain (eqs. 4.5-4.6) and its mapping onto the
ABB controller's joint convention.

ABB convention (a ``jointtarget``): at zero the upper arm is vertical and the forearm
horizontal along base +x; at zero the axes point along base +z (axis 1), +y (axes 2, 3, 5)
and +x (axes 4, 6), positive by the right-hand rule (axis 2 positive tilts the upper arm
forward, axis 3 and axis 5 positive tilt down).

Standard DH (link i: rotate theta_i about z_{i-1}, translate d_i along it, translate a_i along
x_i, rotate alpha_i about x_i), lengths from :data:`~system.robot.irb120_spec.GEOMETRY`:

====  ========  =====  ==========  =====================
 i     a (mm)   d (mm)  alpha (deg) theta_i
====  ========  =====  ==========  =====================
 1       0       290      -90       q1
 2     270         0        0       q2 - 90 deg
 3      70         0      -90       q3
 4       0       302       90       q4
 5       0         0      -90       q5
 6       0        72        0       q6
====  ========  =====  ==========  =====================

Only axis 2 carries an offset; every DH joint axis z_{i-1} coincides with ABB's axis i and
turns the same way. DH frame 6 has x up and z along the flange normal at zero; ABB's
``tool0`` (z out of the flange, x down at zero) is DH frame 6 turned 180 deg about z.
"""

from __future__ import annotations

import numpy as np

from system.robot.irb120_spec import GEOMETRY

G = GEOMETRY
DH_A_M = np.array([0.0, G.upper_arm_m, G.forearm_offset_m, 0.0, 0.0, 0.0])
DH_D_M = np.array([G.base_to_axis2_m, 0.0, 0.0, G.forearm_m, 0.0, G.wrist_to_flange_m])
DH_ALPHA_RAD = np.radians([-90.0, 0.0, -90.0, 90.0, -90.0, 0.0])
DH_THETA_OFFSET_RAD = np.radians([0.0, -90.0, 0.0, 0.0, 0.0, 0.0])

#: ``tool0`` in DH frame 6: a half turn about z.
DH6_TO_TOOL0 = np.diag([-1.0, -1.0, 1.0, 1.0])
#: The link-5 body frame of the URDF (parallel to the base at zero) in DH frame 5.
DH5_TO_LINK5 = np.array([[0.0, 0.0, 1.0, 0.0],
                         [0.0, -1.0, 0.0, 0.0],
                         [1.0, 0.0, 0.0, 0.0],
                         [0.0, 0.0, 0.0, 1.0]])


def abb_to_dh(q_rad: np.ndarray) -> np.ndarray:
    """DH joint angles ``(..., 6)`` from ABB axis angles (radians)."""
    return np.asarray(q_rad, dtype=float) + DH_THETA_OFFSET_RAD


def dh_to_abb(theta_rad: np.ndarray) -> np.ndarray:
    """ABB axis angles ``(..., 6)`` from DH joint angles (radians)."""
    return np.asarray(theta_rad, dtype=float) - DH_THETA_OFFSET_RAD


def dh_transform(a_m: float, alpha_rad: float, d_m: float, theta_rad: float) -> np.ndarray:
    """The link transform ``^{i-1}T_i`` (4, 4) of standard DH (eqs. 4.5-4.6)."""
    ct, st = np.cos(theta_rad), np.sin(theta_rad)
    ca, sa = np.cos(alpha_rad), np.sin(alpha_rad)
    return np.array([[ct, -st * ca, st * sa, a_m * ct],
                     [st, ct * ca, -ct * sa, a_m * st],
                     [0.0, sa, ca, d_m],
                     [0.0, 0.0, 0.0, 1.0]])


def dh_frames(q_rad: np.ndarray) -> np.ndarray:
    """``^0T_i`` for i = 0..6, shape (7, 4, 4), at ABB axis angles ``q_rad`` (6,): the
    products ``^0Q_i = ^0T_1 ... ^{i-1}T_i`` of eq. 4.5."""
    theta = abb_to_dh(q_rad)
    frames = np.empty((7, 4, 4))
    frames[0] = np.eye(4)
    for i in range(6):
        frames[i + 1] = frames[i] @ dh_transform(DH_A_M[i], DH_ALPHA_RAD[i], DH_D_M[i],
                                                 theta[i])
    return frames
