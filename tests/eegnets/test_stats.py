"""Statistical helpers against the thesis' own worked numbers (Tables 2.6-2.13)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats as sps

from eegnets.stats import (
    friedman_test,
    one_sample_ttest,
    peak_amplitude_db,
    peak_latency_s,
    percent_erd,
)

# Table 2.12: MI accuracies of RBF-SVM, LSVM, QDA, LDA, k-NN for subjects 1-10
TABLE_2_12 = np.array([
    [98.3, 96.1, 95.2, 93.1, 92.3], [98.6, 95.3, 94.1, 92.5, 91.4],
    [97.8, 93.7, 92.8, 91.0, 89.8], [99.2, 95.1, 94.4, 92.3, 90.3],
    [97.1, 93.7, 92.4, 90.1, 89.5], [96.2, 96.8, 94.3, 91.1, 88.4],
    [98.4, 93.1, 91.8, 91.1, 86.9], [98.5, 93.5, 92.0, 90.8, 89.1],
    [97.3, 93.5, 91.5, 91.6, 90.2], [98.7, 92.8, 91.6, 90.3, 89.1]])


def test_ttest_reproduces_table_2_7():
    r = one_sample_ttest(np.array([364, 356, 362, 356, 371, 395]), 360.0)   # Table 2.6
    assert r.sample_mean == pytest.approx(367.33, abs=0.01)
    assert r.sd_sample == pytest.approx(14.66, abs=0.01)
    assert r.t_stat == pytest.approx(1.22, abs=0.01)
    assert r.p_value == pytest.approx(0.2752, abs=1e-3)
    assert not r.significant


def test_ttest_on_table_2_9():
    r = one_sample_ttest(np.array([7.8, 8.2, 9.3, 10.2, 10.9]), 9.2)
    assert r.sample_mean == pytest.approx(9.28)
    assert r.sd_sample == pytest.approx(1.30, abs=0.01)
    # t = (9.28 - 9.2) / (1.304 / sqrt 5) = 0.137; Table 2.8 prints 0.13 and p 0.89
    assert r.t_stat == pytest.approx(0.08 / (np.std([7.8, 8.2, 9.3, 10.2, 10.9], ddof=1)
                                              / np.sqrt(5)))
    assert r.p_value == pytest.approx(0.89, abs=0.01)


def test_friedman_reproduces_table_2_10_mi():
    r = friedman_test(TABLE_2_12)
    assert r.rank_sums.tolist() == [11, 19, 31, 39, 50]          # Table 2.12 totals
    assert r.chi2_f == pytest.approx(38.56)                       # Table 2.10
    assert r.critical == pytest.approx(9.488, abs=1e-3) and r.dof == 4
    assert r.rejected
    assert r.chi2_f == pytest.approx(sps.friedmanchisquare(*TABLE_2_12.T).statistic)


def test_friedman_on_tied_classifiers_is_zero_and_not_rejected():
    scores = np.repeat(np.linspace(70, 90, 10)[:, None], 4, axis=1)   # every rank tied
    r = friedman_test(scores)
    assert r.chi2_f == pytest.approx(0.0, abs=1e-9) and not r.rejected
    np.testing.assert_allclose(r.ranks, 2.5)
    with pytest.raises(ValueError, match="datasets >= 2"):
        friedman_test(np.ones(5))


def test_peak_latency_and_amplitude_features():
    t = np.arange(200) / 200.0
    erp = np.exp(-((t - 0.36) ** 2) / (2 * 0.05**2)) + 0.5 * np.exp(-((t - 0.15) ** 2) / 0.001)
    assert peak_latency_s(erp, t) == pytest.approx(0.36, abs=0.005)
    with pytest.raises(ValueError, match="outside the epoch"):
        peak_latency_s(erp, t, (2.0, 3.0))
    x = 1e-6 * np.sin(2 * np.pi * 7.0 * np.arange(2000) / 200.0)
    amp7 = peak_amplitude_db(x, 200.0, (6.5, 7.5))
    amp12 = peak_amplitude_db(x, 200.0, (11.5, 12.5))
    assert amp7 > amp12 + 30


def test_percent_erd():
    t = np.arange(10) / 10.0
    power = np.array([2.0] * 5 + [1.0] * 3 + [3.0] * 2)
    erd = percent_erd(power, t, (0.0, 0.5))
    np.testing.assert_allclose(erd, [0] * 5 + [-50.0] * 3 + [50.0] * 2)
