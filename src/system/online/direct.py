"""The single-process EEG link: the simulated user's blocks go straight to the decoders.

Used by the tests and by the tables (simulated time, so that hundreds of trials take
minutes); :mod:`~system.online.streamed` carries the same blocks over LSL in real time.
"""

from __future__ import annotations

import numpy as np

from system.online.selection import Flash
from system.online.user import SimulatedUser, mi_intent


class DirectLink:
    """The user's EEG for each request of the system, with the user's intent.

    Parameters
    ----------
    user : SimulatedUser
        Who produces the EEG.
    target_body : int
        The object the user wants (the user knows it; the system does not).
    """

    def __init__(self, user: SimulatedUser, target_body: int) -> None:
        self.user, self.target = user, int(target_body)
        self.ch_names, self.sfreq = user.ch_names, user.sfreq

    def intent(self, view: dict) -> str:
        """What the user imagines for the camera view ``view`` (Algorithm 2)."""
        return mi_intent(np.asarray(view["q"]), np.asarray(view["aim"]), int(view["selected"]),
                         bool(view["visible"].get(self.target, False)),
                         np.radians(self.user.model.tolerance_deg))

    def locating(self, view: dict, imagery_s: float, duration_s: float
                 ) -> tuple[np.ndarray, str]:
        return self.user.mi_block(self.intent(view), imagery_s, duration_s)

    def selecting(self, view: dict, flashes: list[Flash], lead_s: float, duration_s: float
                  ) -> tuple[np.ndarray, bool]:
        bodies = view["flash_bodies"]
        target = bodies.index(self.target) if self.target in bodies else None
        return self.user.p300_block(flashes, target, lead_s, duration_s)

    def idle(self, duration_s: float) -> np.ndarray:
        return self.user.rest_block(duration_s)
