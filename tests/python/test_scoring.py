# SPDX-License-Identifier: MIT
"""The experiment's scoring (tvid.experiment.scoring) on hand-made cases: the TP/FP/FN rule,
measurement-window time, onset versus confirmation, counts and lags, Welch's test. Moved whole
from test_experiment.py."""
import math

import numpy as np
import pytest
from scipy import stats

from tvid.experiment import scoring

M = scoring.M


@pytest.mark.parametrize("t_d, kind", [
    (None, "FN"), (math.nan, "FN"),
    (M, "FP"),                      # the bounds are strict: exactly at M is not after it
    (np.nextafter(M, 100.0), "TP"),
    (M + 0.01, "TP"), (50.0, "TP"), (59.99, "TP"),
    (60.0, "FP"),                   # exactly at the 60 s limit: outside
    (60.01, "FP"), (81.0, "FP"),
    (40.0, "FP"), (0.0, "FP"), (-3.0, "FP"),   # before M, and during the run-in
])
def test_classify_boundaries(t_d, kind):
    assert scoring.classify(t_d) == kind


def test_score_run_uses_measurement_window_time():
    run_in = 15.0
    # confirmation at recording time 15 + 45 = 60 s -> window time 45 s: TP, lag 4.04 s
    o = scoring.score_run(run_in + 44.0, run_in + 45.0, run_in, subjective_lag=4.5)
    assert o.kind == "TP" and o.t_d == pytest.approx(45.0) and o.lag == pytest.approx(45.0 - M)
    assert o.onset == pytest.approx(44.0) and o.subjective_lag == 4.5
    # the same recording time with run-in 0 would be past 60 s: FP
    assert scoring.score_run(59.0, 60.0, 0.0).kind == "FP"
    # a detection during the run-in: negative window time, FP
    o = scoring.score_run(8.0, 11.0, run_in)
    assert o.kind == "FP" and o.t_d == pytest.approx(-4.0)
    # no detection
    o = scoring.score_run(None, None, run_in)
    assert o.kind == "FN" and o.t_d is None and o.lag is None


def test_score_on_onset_versus_confirmation():
    run_in = 10.0
    onset, conf = run_in + 39.0, run_in + 42.0          # onset before M, confirmed after it
    assert scoring.score_run(onset, conf, run_in, on="confirmation").kind == "TP"
    assert scoring.score_run(onset, conf, run_in, on="onset").kind == "FP"
    onset, conf = run_in + 58.0, run_in + 61.0          # onset inside, confirmation past 60 s
    assert scoring.score_run(onset, conf, run_in, on="confirmation").kind == "FP"
    assert scoring.score_run(onset, conf, run_in, on="onset").kind == "TP"
    with pytest.raises(ValueError):
        scoring.score_run(1.0, 2.0, 0.0, on="middle")
    with pytest.raises(ValueError):
        scoring.score_run(1.0, None, 0.0)


def test_confusion_counts_and_lags():
    outs = [scoring.score_run(None if t is None else t - 1.0, t, 5.0)
            for t in (None, 50.0, 52.0, 44.0, 70.0, 5.0 + 46.0, None)]
    # window times: -, 45 (TP), 47 (TP), 39 (FP), 65 (FP), 46 (TP), -
    c = scoring.confusion(outs)
    assert (c.TP, c.FP, c.TN, c.FN, c.n) == (3, 2, 0, 2, 7)
    assert sorted(c.tp_lags) == pytest.approx(sorted([45.0 - M, 47.0 - M, 46.0 - M]))


def test_welch_against_scipy():
    rng = np.random.default_rng(4)
    a = rng.normal(4.0, 1.0, 40)
    b = rng.normal(4.5, 2.0, 72)
    t, df, p = scoring.welch(a, b)
    ref = stats.ttest_ind(a, b, equal_var=False)
    assert t == pytest.approx(ref.statistic) and p == pytest.approx(ref.pvalue)
    if hasattr(ref, "df"):                       # scipy >= 1.11 reports the Welch df
        assert df == pytest.approx(float(ref.df))
    ls = scoring.lag_stats(list(a) + [None, math.nan], b)
    assert ls.n == 40 and ls.median == pytest.approx(np.median(a)) and ls.n_subj == 72
    assert ls.sd == pytest.approx(np.std(a, ddof=1))
    assert math.isnan(scoring.welch([1.0], b)[0])
