"""The exact line search's breakpoints and minimiser (snake_mjx/solver/linesearch.py) against a
float64 bisection of the same piecewise-linear derivative, on random rows of every kind the soft
floor's solve has: equalities, friction-loss (Huber) rows, contacts and limits. The search on a
real solver state against MJX's zoom is in tests/test_newton.py."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from snake_mjx.solver import linesearch


def _rows(seed: int, ne: int = 3, nf: int = 14, nc: int = 200):
    """Random rows in MJX's order (equalities, friction, contacts): Jaref, J p, D, frictionloss,
    and the Gauss term's (slope, curvature) at a = 0, as float32 (what the solver holds)."""
    rng = np.random.default_rng(seed)
    n = ne + nf + nc
    jaref = rng.normal(0.0, 1.0, n)
    jv = rng.normal(0.0, 1.0, n)
    jv[rng.random(n) < 0.05] = 0.0  # rows the direction does not move
    efc_D = rng.uniform(0.01, 0.1, n)  # the soft floor's range (0.010-0.104 at rest)
    frictionloss = np.zeros(n)
    frictionloss[ne:ne + nf] = rng.uniform(0.0, 0.2, nf)  # |x| < r f on some rows, beyond on others
    frictionloss[ne] = 0.0  # a friction row without loss: always quadratic
    gauss = (-rng.uniform(1.0, 5.0), rng.uniform(0.1, 1.0))
    return [np.float32(a) for a in (jaref, jv, efc_D, frictionloss)], [np.float32(g) for g in gauss]


def _derivative(a, rows, gauss, ne, nf, huber):
    """f'(a) in float64, row by row as MJX's `_LSPoint` defines the cost pieces."""
    jaref, jv, efc_D, f = (np.asarray(r, np.float64) for r in rows)
    x = jaref + a * jv
    row = efc_D * jv * x
    side = np.arange(x.size) >= ne + nf
    row[side & (x >= 0)] = 0.0
    fr = (np.arange(x.size) >= ne) & ~side & (f > 0) & huber
    rf = f / efc_D
    row = np.where(fr & (x <= -rf), -f * jv, np.where(fr & (x >= rf), f * jv, row))
    return gauss[0] + 2.0 * gauss[1] * a + row.sum()


def _bisect(rows, gauss, ne, nf, huber):
    lo, hi = 0.0, 1.0
    while _derivative(hi, rows, gauss, ne, nf, huber) < 0:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _derivative(mid, rows, gauss, ne, nf, huber) < 0 else (lo, mid)
    return 0.5 * (lo + hi)


@pytest.fixture(scope="module")
def exact_alpha():
    def fn(jaref, jv, efc_D, frictionloss, gauss, ne, nf, huber):
        slope0, curve0, at, d1, d2 = linesearch.breakpoints(jaref, jv, efc_D, frictionloss, ne, nf, huber)
        return linesearch.minimiser(slope0 + gauss[0], curve0 + gauss[1], at, d1, d2)
    return jax.jit(fn, static_argnums=(5, 6, 7))


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("huber", [True, False])
def test_minimiser_is_the_zero_of_the_piecewise_derivative(exact_alpha, seed, huber):
    ne, nf = 3, 14
    rows, gauss = _rows(seed, ne, nf)
    want = _bisect(rows, gauss, ne, nf, huber)
    got = float(exact_alpha(*rows, jnp.array(gauss), ne, nf, huber))
    jaref, jv = rows[0].astype(np.float64), rows[1].astype(np.float64)
    crossings = np.sum((-jaref / np.where(jv == 0, 1, jv) > 0) & (-jaref / np.where(jv == 0, 1, jv) < want))
    assert crossings > 10  # rows change piece before the minimum: the sort and the sums matter
    assert got == pytest.approx(want, rel=1e-4)


def test_minimiser_beyond_every_breakpoint_and_at_zero(exact_alpha):
    ne, nf = 0, 0
    jaref = np.float32([-1.0, -2.0, 0.5])  # two contacts pressing, one apart
    jv = np.float32([1.0, 4.0, 1.0])  # p releases all three
    efc_D = np.float32([1.0, 1.0, 1.0])
    rows = [jaref, jv, efc_D, np.zeros(3, np.float32)]
    # the Gauss term alone pulls far past the rows' breakpoints (1 and 0.5)
    gauss = (np.float32(-10.0), np.float32(1.0))
    want = _bisect(rows, gauss, ne, nf, False)
    assert want > 1.0
    assert float(exact_alpha(*rows, jnp.array(gauss), ne, nf, False)) == pytest.approx(want, rel=1e-5)
    # not a descent direction (f'(0) > 0): no step
    gauss = (np.float32(10.0), np.float32(1.0))
    assert float(exact_alpha(*rows, jnp.array(gauss), ne, nf, False)) == 0.0
