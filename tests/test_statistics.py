"""Bootstrap intervals cover the mean as often as they say; Holm's correction as published."""

import numpy as np

from coloc_fg.statistics import bootstrap_interval, holm, wilcoxon_p


def test_the_interval_covers_the_true_mean_about_95_percent_of_the_time():
    rng = np.random.default_rng(3)
    hits = 0
    for _ in range(300):
        low, high = bootstrap_interval(rng.normal(1.0, 0.5, 30), rng, resamples=1000)
        hits += low <= 1.0 <= high
    # the percentile bootstrap undercovers slightly with 30 samples: 0.90-0.98 accepted
    assert 0.90 <= hits / 300 <= 0.98


def test_too_few_values_give_no_interval():
    assert all(np.isnan(bootstrap_interval(np.array([1.0]), np.random.default_rng(0))))


def test_holm_steps_down_and_keeps_nans():
    got = holm([0.01, float("nan"), 0.04, 0.03])
    assert np.isnan(got[1])
    assert np.allclose([got[0], got[2], got[3]], [0.03, 0.06, 0.06])  # 3 x, 2 x, then the max
    assert holm([0.5, 0.9]) == [1.0, 1.0]  # capped at 1


def test_wilcoxon_without_a_difference():
    assert wilcoxon_p(np.zeros(5)) == 1.0 and np.isnan(wilcoxon_p(np.zeros(0)))
    assert wilcoxon_p(np.arange(1.0, 11.0)) < 0.01
