"""Leave one subject out (``data.split.protocol=loso``) through both evaluation paths: the
scikit-learn rows (``evaluate_estimator``) and the train.py runner, as the table scripts
use them."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from eegnets.epochs import evaluation_units, load_subject_epochs
from eegnets.evaluation import evaluate_estimator
from eegnets.reference import csp_lda
from eegnets.synthetic import SyntheticMotorImagery
from eegnets.tables import Row, comparison_table, run_rows, signal_overrides, table_parser

TINY = ["data.source.n_sessions=2", "data.source.trials_per_session=9", "trainer.max_epochs=1"]
def test_sklearn_loso_on_separable_mi_is_far_above_chance(mi_paradigm):
    """Left vs right with deep ERD: CSP + LDA trained on two subjects decodes the third."""
    source = SyntheticMotorImagery(n_subjects=3, n_sessions=2, trials_per_session=20, snr=2.0,
                                   erd_depth=0.9, classes=("left", "right"))
    paradigm = replace(mi_paradigm, classes=("left", "right"),
                       event_map={"left": "left", "right": "right"})
    units = evaluation_units([load_subject_epochs(source, s, paradigm)
                              for s in source.subjects], "loso")
    rows = [r for u in units for r in evaluate_estimator(lambda e: csp_lda(), u, "loso", 1)]
    assert [r["subject"] for r in rows] == [1, 2, 3]
    ca = np.array([r["ca"] for r in rows])
    assert ca.mean() > 70.0 and ca.min() > 60.0            # chance is 50 %
    assert all(r["ct_s"] > 0 for r in rows)


@pytest.mark.slow
def test_tiny_loso_table_with_a_cnn_and_a_sklearn_row(tmp_path):
    """2 subjects x 18 trials, 1 epoch: each subject is held out once, the CNN fits on the
    other subject only, and the comparison table has both rows."""
    args = table_parser("t", ["MI"], str(tmp_path)).parse_args(
        ["--subjects", "1", "2", "--runs", "1", "--protocol", "loso"])
    overrides = signal_overrides(args, "MI", {"MI": ("synthetic_mi", TINY)})
    assert "data.split.protocol=loso" in overrides
    rows = (Row("MI", "CSP + LDA", {}, make=lambda e: csp_lda()),
            Row("MI", "CSP + CNN", {"ca": 95.58}, experiment="mi_csp_cnn"))
    results = run_rows(rows, overrides, args.subjects, 1, 0, tmp_path)
    cnn = [r for r in results if r["classifier"] == "CSP + CNN"]
    assert [(r["subject"], r["held_out"]) for r in cnn] == [(1, 1), (2, 2)]
    assert all(r["n_test"] == 18 and r["n_fit"] + r["n_val"] == 18 for r in cnn)
    assert {r["subject"] for r in results if r["classifier"] == "CSP + LDA"} == {1, 2}
    _, md = comparison_table(rows, results)
    assert "| MI | CSP + LDA |" in md and "| MI | CSP + CNN |" in md and "not run" not in md
    assert "(loso)" in (tmp_path / "mi_csp_cnn" / "results.md").read_text()
