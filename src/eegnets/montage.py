"""Channel set of the thesis and scalp positions used by the synthetic generator.

The thesis records Fz, C3, C4, Cz, P3, P4, Pz, O1, O2 at 200 Hz (2.4, 2.5.1) and uses
C3, C4, Cz, P3, P4, Pz for motor imagery and Fz, Cz, Pz for P300 (2.4); the data configs
(`configs/data/`) pick them, the tests check the configs against these constants.
"""

from __future__ import annotations

import mne
import numpy as np

THESIS_CHANNELS: tuple[str, ...] = ("Fz", "C3", "C4", "Cz", "P3", "P4", "Pz", "O1", "O2")
THESIS_SFREQ_HZ: float = 200.0
MI_CHANNELS: tuple[str, ...] = ("C3", "C4", "Cz", "P3", "P4", "Pz")
P300_CHANNELS: tuple[str, ...] = ("Fz", "Cz", "Pz")

_TEMPLATE = "colin27_1020"  # MNE's 10-20 template head (positions in metres)


def scalp_positions(names: tuple[str, ...] | list[str]) -> np.ndarray:
    """Return the (n, 3) positions in metres of 10-20 electrode ``names`` on MNE's template.

    Raises ``ValueError`` naming any label the template does not know.
    """
    positions = mne.channels.make_standard_montage(_TEMPLATE).get_positions()["ch_pos"]
    unknown = [n for n in names if n not in positions]
    if unknown:
        raise ValueError(f"unknown 10-20 electrode name(s) {unknown}; template {_TEMPLATE!r}")
    return np.array([positions[n] for n in names], dtype=float)


def template_montage() -> mne.channels.DigMontage:
    """The 10-20 template montage attached to generated recordings (for topomaps)."""
    return mne.channels.make_standard_montage(_TEMPLATE)
