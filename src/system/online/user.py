"""A simulated user who wants one object and produces EEG for it (4.2, 4.5.3).

The user sees the monitor (which objects the camera shows, and whether the target is
wholly in the image) and the table (where the target is). In a locating window it imagines
what Algorithm 2 needs: rest once the target is wholly in view, else feet to select the
joint that has further to turn, else the hand that turns it the right way. In a selection
it attends to the target's centroid, so that each of its flashes evokes a P300. With
probability ``inattention`` per window (or per selection) the user does not do the task:
rests instead of imagining, or watches no centroid.

EEG comes from the project's synthetic generators (:mod:`eegnets.synthetic`) for the same
subject the decoders were trained on: :meth:`~eegnets.synthetic.base.SyntheticEEG.
synthesize` gives a block with the user's events, so the signal quality of each simulated
subject is that of its synthetic recordings. Reaction times delay the start of imagery
after a cue; they are our assumption (the thesis gives none).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eegnets.synthetic import SyntheticMotorImagery, SyntheticP300
from eegnets.synthetic.base import Event
from system.online.localization import PAN, TILT
from system.online.selection import Flash
from system.robot.kinematics import camera_pose


def _tilt_up_sign() -> float:
    """+1 if a positive turn of axis 5 raises the camera's optical axis at the observation
    posture, else -1 (what "tilt up" means for left-hand imagery)."""
    q = np.zeros(6)
    q[4] = 0.05
    up = camera_pose(q)[2, 2]
    q[4] = -0.05
    return 1.0 if up > camera_pose(q)[2, 2] else -1.0


TILT_UP_SIGN = _tilt_up_sign()


@dataclass(frozen=True)
class UserModel:
    """Behaviour of a simulated user (our assumptions; the thesis gives none).

    ``reaction_s``/``reaction_sd_s``: delay from a cue to the start of imagery;
    ``inattention``: probability that a window (locating) or a selection is not attended;
    ``tolerance_deg``: the pan/tilt error the user leaves alone (the target is in view).
    """

    reaction_s: float = 0.3
    reaction_sd_s: float = 0.1
    inattention: float = 0.05
    tolerance_deg: float = 4.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.inattention <= 1.0:
            raise ValueError(f"inattention must be in [0, 1], got {self.inattention}")
        if self.reaction_s < 0 or self.reaction_sd_s < 0:
            raise ValueError("reaction times must be >= 0")


def mi_intent(q_rad: np.ndarray, aim_q_rad: np.ndarray, selected: int, target_in_view: bool,
              tolerance_rad: float) -> str:
    """What a user who wants the camera at ``aim_q_rad`` imagines now (Algorithm 2).

    ``"rest"`` when the target is wholly in view (or the camera within ``tolerance_rad`` of
    the aim); otherwise the joint with the larger error (pan or tilt) is needed: ``"feet"``
    if another is selected, else ``"left"`` (anticlockwise: pan left, tilt up) or
    ``"right"``.
    """
    if target_in_view:
        return "rest"
    pan_err = float(np.angle(np.exp(1j * (aim_q_rad[0] - q_rad[0]))))
    tilt_err = float(aim_q_rad[4] - q_rad[4])
    if max(abs(pan_err), abs(tilt_err)) <= tolerance_rad:
        return "rest"
    needed = PAN if abs(pan_err) >= abs(tilt_err) else TILT
    if needed != selected:
        return "feet"
    if needed == PAN:
        return "left" if pan_err > 0 else "right"
    return "left" if tilt_err * TILT_UP_SIGN > 0 else "right"


class SimulatedUser:
    """One simulated subject: its MI and P300 EEG and its choices.

    Parameters
    ----------
    subject : int
        The synthetic subject (1-based), the one the decoders were trained on.
    mi_source, p300_source : SyntheticMotorImagery, SyntheticP300
        The generators of the training data (same seed and settings).
    model : UserModel
        Reaction times and inattention.
    rng : numpy Generator
        Every draw of the user (EEG background, reactions, inattention).
    """

    def __init__(self, subject: int, mi_source: SyntheticMotorImagery,
                 p300_source: SyntheticP300, model: UserModel,
                 rng: np.random.Generator) -> None:
        if tuple(mi_source.channels) != tuple(p300_source.channels) \
                or mi_source.sfreq != p300_source.sfreq:
            raise ValueError("the MI and P300 generators must share channels and sampling rate")
        self.subject, self.model, self.rng = subject, model, rng
        self.mi_source, self.p300_source = mi_source, p300_source
        self.ch_names = list(mi_source.channels)
        self.sfreq = float(mi_source.sfreq)

    def attends(self) -> bool:
        """Whether the user does the task this time (1 - inattention)."""
        return bool(self.rng.random() >= self.model.inattention)

    def reaction_s(self) -> float:
        m = self.model
        return float(max(self.rng.normal(m.reaction_s, m.reaction_sd_s), 0.0))

    def mi_block(self, intent: str, imagery_s: float, duration_s: float) -> tuple[np.ndarray, str]:
        """EEG (n_channels, n) volts of one locating window: ``intent`` imagined from the
        reaction time until ``imagery_s`` after the cue (rest if inattentive); returns the
        block and what was actually imagined."""
        done = intent if intent == "rest" or self.attends() else "rest"
        start = self.reaction_s()
        events = [Event(start, max(imagery_s - start, 0.1), done)] if done != "rest" else []
        return self.mi_source.synthesize(self.subject, events, duration_s, self.rng), done

    def rest_block(self, duration_s: float) -> np.ndarray:
        """EEG of a user waiting (no task), e.g. while the arm moves."""
        return self.mi_source.synthesize(self.subject, [], duration_s, self.rng)

    def p300_block(self, flashes: list[Flash], target_index: int | None, lead_s: float,
                   duration_s: float, flash_s: float = 0.1) -> tuple[np.ndarray, bool]:
        """EEG of one selection: every flash at ``lead_s + onset`` evokes a VEP, the
        attended one (``target_index``, if the user attends) a P300 too; returns the block
        and whether the user attended."""
        attended = target_index is not None and self.attends()
        events = [Event(lead_s + f.onset_s, flash_s,
                        "target" if attended and f.index == target_index else "nontarget")
                  for f in flashes]
        return self.p300_source.synthesize(self.subject, events, duration_s, self.rng), attended
