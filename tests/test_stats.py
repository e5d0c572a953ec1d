"""snake_mjx.analysis.stats on fixtures with known answers: what decides a claim."""

from __future__ import annotations

import math

import numpy as np
import pytest

from snake_mjx.analysis.stats import cliffs_delta, compare, mann_whitney_p, median_ci, runs_needed


def test_fully_separated_samples_have_delta_minus_one_and_the_smallest_exact_p():
    a, b = np.arange(5.0), np.arange(10.0, 15.0)
    assert cliffs_delta(a, b) == -1.0 and cliffs_delta(b, a) == 1.0
    assert mann_whitney_p(a, b) == pytest.approx(2 / math.comb(10, 5))  # 0.0079: 5 runs against 5


def test_identical_samples_show_no_effect():
    a = np.array([3.0, 1.0, 2.0, 5.0])
    assert cliffs_delta(a, a) == 0.0
    assert mann_whitney_p(a, a) == pytest.approx(1.0)
    assert runs_needed(0.0) == math.inf


def test_delta_counts_pairs():
    # a = [1, 3], b = [2]: one pair a < b, one a > b
    assert cliffs_delta([1.0, 3.0], [2.0]) == 0.0
    assert cliffs_delta([1.0, 1.5], [2.0, 0.5]) == 0.0
    assert cliffs_delta([1.0], [2.0, 3.0, 0.0]) == pytest.approx(-1 / 3)


def test_a_diverged_run_is_the_worst_f():
    assert cliffs_delta([np.nan, 1.0], [2.0, 3.0]) == 0.0  # nan -> inf: above both, 1.0 below both
    assert median_ci([np.nan, np.nan, 1.0])[0] == math.inf


def test_runs_needed_is_noethers_formula():
    # delta = 0.5: p = 0.25, n = (1.95996 + 0.84162)^2 / (6 * 0.0625) = 20.93 -> 21
    assert runs_needed(0.5) == 21 and runs_needed(-0.5) == 21
    assert runs_needed(1.0) == 6  # p = 0: (2.8016)^2 / (6 * 0.25) = 5.23 -> 6
    assert runs_needed(0.2) > runs_needed(0.5) > runs_needed(0.9)


def test_the_bootstrap_interval_covers_the_true_median_as_often_as_it_says():
    rng = np.random.default_rng(7)
    covered = 0
    for i in range(200):
        x = rng.lognormal(mean=np.log(1000.0), sigma=0.5, size=25)  # true median 1000
        m, lo, hi = median_ci(x, n_boot=2000, seed=i)
        assert lo <= m <= hi
        covered += lo <= 1000.0 <= hi
    assert 0.88 <= covered / 200 <= 0.995  # nominal 95%; the percentile bootstrap of a median is close


def test_compare_on_a_known_shift():
    rng = np.random.default_rng(3)
    a = rng.normal(1000.0, 100.0, 40)
    b = rng.normal(1300.0, 100.0, 40)
    c = compare(a, b)
    assert c.delta < -0.9 and c.p < 1e-6 and c.runs_needed <= 8
    assert c.median_a[1] < 1000.0 < c.median_a[2] and c.median_b[1] < 1300.0 < c.median_b[2]
    assert compare(a, b) == c  # seeded: a table regenerates the same
