"""Synthetic multi-subject EEG recordings (the embedded default data)."""

from eegnets.synthetic.base import Background, SyntheticEEG
from eegnets.synthetic.errp import SyntheticErrP
from eegnets.synthetic.motor_imagery import MI_CLASSES, SyntheticMotorImagery
from eegnets.synthetic.p300 import SyntheticP300
from eegnets.synthetic.ssvep import SyntheticSSVEP, ssvep_class

__all__ = ["Background", "MI_CLASSES", "SyntheticEEG", "SyntheticErrP", "SyntheticMotorImagery",
           "SyntheticP300", "SyntheticSSVEP", "ssvep_class"]
