"""Statistics for deciding whether one condition's f is smaller than another's, from few runs.

A run's f is one draw of a noisy (on the hard floor, chaotic) system, and one run standing still
has f = A/V in the millions, so the comparison is by ranks and medians, not means:

- `median_ci`: the median with a percentile-bootstrap confidence interval;
- `cliffs_delta`: the effect size delta = P(a > b) - P(a < b), in [-1, 1] (negative: a tends to
  be smaller), Cliff (1993); it is the rank-biserial correlation of the Mann-Whitney U test;
- `mann_whitney_p`: the two-sided Mann-Whitney U test's p (scipy; exact for small samples);
- `runs_needed`: runs per condition for a two-sided rank test at level alpha to detect an
  effect delta with the given power, Noether's (1987) formula
  n = (z_{1-alpha/2} + z_{power})^2 / (6 (p - 1/2)^2) with p = P(a < b) + P(tie)/2 = (1 - delta)/2;
- `compare`: all of them for one pair.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


def median_ci(x, level: float = 0.95, n_boot: int = 10_000, seed: int = 0) -> tuple[float, float, float]:
    """(median, low, high): the sample median and the percentile-bootstrap interval at `level`
    (`n_boot` resamples with a fixed seed, so a table regenerates the same). Non-finite runs
    (diverged) count as +inf, the worst f."""
    x = np.where(np.isfinite(np.asarray(x, np.float64)), x, np.inf)
    if x.size == 0:
        raise ValueError("median_ci needs at least one run")
    rng = np.random.default_rng(seed)
    boot = np.median(rng.choice(x, size=(n_boot, x.size), replace=True), axis=1)
    tail = (1.0 - level) / 2.0
    low = float(np.quantile(boot, tail, method="lower"))
    high = float(np.quantile(boot, 1.0 - tail, method="higher"))
    return float(np.median(x)), low, high


def cliffs_delta(a, b) -> float:
    """P(a > b) - P(a < b) over all pairs of runs: -1 when every a is below every b."""
    a, b = (np.where(np.isfinite(np.asarray(v, np.float64)), v, np.inf) for v in (a, b))
    gt = np.sum(a[:, None] > b[None, :])
    lt = np.sum(a[:, None] < b[None, :])
    return float(gt - lt) / (a.size * b.size)


def mann_whitney_p(a, b) -> float:
    """Two-sided p of the Mann-Whitney U test of a against b."""
    from scipy import stats

    a, b = (np.where(np.isfinite(np.asarray(v, np.float64)), v, np.inf) for v in (a, b))
    return float(stats.mannwhitneyu(a, b, alternative="two-sided").pvalue)


def runs_needed(delta: float, alpha: float = 0.05, power: float = 0.8) -> float:
    """Runs per condition (equal groups) for the rank test to detect `delta` (Noether 1987);
    inf when delta is 0 (no effect to detect)."""
    from scipy.stats import norm

    if not -1.0 <= delta <= 1.0:
        raise ValueError(f"delta must be in [-1, 1], got {delta}")
    if delta == 0.0:
        return math.inf
    z = norm.ppf(1.0 - alpha / 2.0) + norm.ppf(power)
    p = (1.0 - delta) / 2.0
    return math.ceil(z * z / (6.0 * (p - 0.5) ** 2))


class Comparison(NamedTuple):
    median_a: tuple[float, float, float]  # median, CI low, CI high
    median_b: tuple[float, float, float]
    delta: float  # Cliff's delta of a against b (negative: a smaller)
    p: float  # Mann-Whitney, two-sided
    runs_needed: float  # per condition, for 80% power at 5% (Noether)


def compare(a, b, level: float = 0.95) -> Comparison:
    """Whether a's f is smaller than b's: medians with bootstrap CIs, the effect size, the rank
    test, and how many runs each side would need to decide an effect of the observed size."""
    delta = cliffs_delta(a, b)
    return Comparison(median_ci(a, level), median_ci(b, level), delta, mann_whitney_p(a, b),
                      runs_needed(delta))
