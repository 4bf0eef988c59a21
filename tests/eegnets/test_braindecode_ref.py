"""The braindecode reference rows (optional dependency; skipped without braindecode)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("braindecode")

from eegnets.classifiers.braindecode_ref import BraindecodeClassifier  # noqa: E402
from eegnets.epochs import load_subject_epochs  # noqa: E402
from eegnets.evaluation import evaluate_estimator  # noqa: E402
from eegnets.synthetic import SyntheticMotorImagery  # noqa: E402
from eegnets.tables import reference_rows  # noqa: E402


def test_shallow_fbcsp_row_learns_separable_mi(mi_paradigm):
    """Left vs right with deep ERD, 60 training trials: the MI row's network (its budget cut
    to 15 epochs to stay quick) is far above the 50 % chance level, and has a CT."""
    source = SyntheticMotorImagery(n_subjects=1, n_sessions=3, trials_per_session=30, snr=2.0,
                                   erd_depth=0.9, classes=("left", "right"))
    paradigm = replace(mi_paradigm, classes=("left", "right"),
                       event_map={"left": "left", "right": "right"})
    epochs = load_subject_epochs(source, 1, paradigm)
    rows, notes = reference_rows(["MI"])
    row = next(r for r in rows if r.name == "ShallowFBCSPNet (braindecode, reference)")
    assert not notes and row.runnable
    result = evaluate_estimator(lambda e: row.make(e).set_params(max_epochs=15), epochs,
                                "session", runs=1)[0]
    assert result["ca"] > 75.0 and result["kappa"] > 0.5
    assert result["ct_s"] > 0


def test_estimator_api_and_errors():
    rng = np.random.default_rng(0)
    X = rng.normal(size=(24, 3, 201)).astype(np.float32)
    y = np.repeat(["a", "b"], 12)
    clf = BraindecodeClassifier("EEGNet", max_epochs=2, class_weight="balanced").fit(X, y)
    proba = clf.predict_proba(X[:5])
    assert proba.shape == (5, 2) and np.allclose(proba.sum(axis=1), 1.0, atol=1e-5)
    assert set(clf.predict(X)) <= {"a", "b"} and clf.n_epochs_ <= 2
    with pytest.raises(ValueError, match="model must name a network of braindecode.models"):
        BraindecodeClassifier("NoSuchNet", max_epochs=1).fit(X, y)
    with pytest.raises(ValueError, match="class_weight must be one of"):
        BraindecodeClassifier(class_weight="balance").fit(X, y)
