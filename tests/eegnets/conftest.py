"""eegnets fixtures: small synthetic recordings and the thesis' two paradigms."""

from __future__ import annotations

import pytest

from eegnets.epochs import Paradigm
from eegnets.montage import MI_CHANNELS, P300_CHANNELS
from eegnets.preprocessing import BandpassSpec
from eegnets.synthetic import SyntheticMotorImagery, SyntheticP300


@pytest.fixture(scope="session")
def mi_paradigm() -> Paradigm:
    return Paradigm(name="mi", classes=("left", "right", "feet"),
                    event_map={"left": "left", "right": "right", "feet": "feet"},
                    ignore=("fixation", "rest"),
                    picks=MI_CHANNELS, tmin_s=0.5, tmax_s=3.5,
                    band=BandpassSpec(8.0, 24.0, "ellip", 3))


@pytest.fixture(scope="session")
def p300_paradigm() -> Paradigm:
    return Paradigm(name="p300", classes=("nontarget", "target"),
                    event_map={"nontarget": "nontarget", "target": "target"},
                    ignore=("fixation", "cue"),
                    picks=P300_CHANNELS, tmin_s=0.0, tmax_s=1.0,
                    band=BandpassSpec(1.0, 10.0, "cheby1", 4, rp_db=0.5))


@pytest.fixture(scope="session")
def mi_with_rest() -> SyntheticMotorImagery:
    return SyntheticMotorImagery(n_subjects=2, n_sessions=2, trials_per_session=40,
                                 classes=("left", "right", "feet", "rest"))


@pytest.fixture(scope="session")
def p300_source() -> SyntheticP300:
    return SyntheticP300(n_subjects=2, n_sessions=3, trials_per_session=20)
