"""Synthetic multi-subject EEG recordings (the embedded default data)."""

from eegnets.synthetic.base import Background, SyntheticEEG
from eegnets.synthetic.motor_imagery import MI_CLASSES, SyntheticMotorImagery
from eegnets.synthetic.p300 import SyntheticP300

__all__ = ["Background", "MI_CLASSES", "SyntheticEEG", "SyntheticMotorImagery", "SyntheticP300"]
