"""Algorithm 2 (object localization, 4.2): MI turns the camera until the target is in view.

Feet imagery toggles the selected joint between pan (axis 1) and tilt (axis 5); left-hand
imagery turns it anticlockwise (pan left / tilt up), right-hand imagery clockwise (pan
right / tilt down). Each window that decodes no MI (rest, or unsure) counts up; any MI
resets the count to 1; the phase ends when the count passes 2, i.e. after two consecutive
windows with no MI (Algorithm 2, lines 12-23).
"""

from __future__ import annotations

from dataclasses import dataclass

PAN, TILT = 1, 5  # the axes Algorithm 2 turns
NO_MI = ("rest", "unsure")  # decoder outputs that are "MI not detected"
MI_COMMANDS = ("left", "right", "feet")


@dataclass(frozen=True)
class Step:
    """What one decoded window asks of the arm: ``joint`` to turn by ``direction`` steps
    (+1 anticlockwise, -1 clockwise; 0: no motion), the selection after it, and whether the
    phase is over."""

    joint: int
    direction: int
    selected: int
    done: bool


class Localizer:
    """The state of Algorithm 2: the selected joint and the no-MI count.

    Parameters
    ----------
    no_mi_windows : int
        Consecutive windows without MI that end the phase (2 in Algorithm 2).
    """

    def __init__(self, no_mi_windows: int = 2) -> None:
        if no_mi_windows < 1:
            raise ValueError(f"no_mi_windows must be >= 1, got {no_mi_windows}")
        self.no_mi_windows = no_mi_windows
        self.selected = PAN  # "Default Joint <- 1st joint (Pan)"
        self.count = 1
        self.done = False

    def update(self, label: str) -> Step:
        """Apply one decoded window's label (a class name or ``"unsure"``)."""
        if self.done:
            raise RuntimeError("localization is over; start a new Localizer")
        if label in NO_MI:
            self.count += 1
            self.done = self.count > self.no_mi_windows
            return Step(self.selected, 0, self.selected, self.done)
        if label not in MI_COMMANDS:
            raise ValueError(f"unknown MI label {label!r}; expected one of "
                             f"{MI_COMMANDS + NO_MI}")
        self.count = 1
        if label == "feet":
            self.selected = TILT if self.selected == PAN else PAN
            return Step(self.selected, 0, self.selected, False)
        return Step(self.selected, 1 if label == "left" else -1, self.selected, False)
